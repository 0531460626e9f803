"""Re-seat a part where the neighbours it is seated against are now, when they moved together.

A part's goal is where it sits against its neighbours in the assembly. A push can move a whole
sub-assembly a few mm (kit_chair ``push@3``: the seat pushed, both frames and the seat 5.1-5.7 mm
along x and 0.26 deg turned, each within the run's tolerances, so done). The backrest's goal is
wedged between the frames' posts, 54 mm over the seat, held by nothing but that fit: let go at
its planned goal among the moved frames, it touches one frame and not the other and slides down
onto the seat, 54.6 mm off; re-seated at the same goal it slid again (the recovery then ended:
never twice the same event). A person seats it between the frames where they are. With
:func:`follow_moved_neighbours`, a step whose goal touches done parts only (in the assembly, at
their goals), all moved by about the same displacement (a rigid move: within :data:`AGREE_M`
and :data:`AGREE_RAD` of each other), is retargeted by that displacement, when the object
planner's start check passes there. A part whose neighbours did not all move, or moved apart,
keeps its goal. Only a recovery uses it. Units: m, rad.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.object_planning import Scene, start_check

TOUCH_M = 0.001  # parts this close at their goals are seated against each other
AGREE_M = 0.001  # neighbours' displacements this close (translation) move together
AGREE_RAD = np.radians(0.2)  # and this close in rotation
MOVED_M = 5e-4  # a done part more than this off its goal moved (as unstick's done-but-off)


def follow_moved_neighbours(task, steps, poses: dict, tolerances: tuple[float, float]) -> tuple[list, dict]:
    """``(steps, followed)``: each step of ``steps`` whose target is its part's goal and whose
    neighbours there (:func:`neighbours_at_goal`, the parts not moved by ``steps``) are all done
    (within ``tolerances`` of their goals at ``poses``) and moved together (:func:`common_shift`)
    is retargeted by their displacement, when it is within ``tolerances`` of its goal there and
    the start check passes; ``followed`` is ``{part: [the neighbours it follows]}``."""
    moving = {s.part for s in steps}
    out, followed, scene = [], {}, None
    for step in steps:
        part = task.part(step.part)
        if pose_error(step.target, part.goal)[0] > 1e-9:
            out.append(step)
            continue
        near = [n for n in neighbours_at_goal(task, step.part) if n not in moving]
        shift = common_shift(task, near, poses, tolerances, step.target)
        target = None if shift is None else shift @ step.target
        if target is not None and _within(pose_error(target, part.goal), tolerances):
            scene = scene or Scene(task)  # judged done there, and free of the parts where they lie
            if start_check(scene, {**poses, step.part: target}, step.part)(target):
                out.append(dataclasses.replace(step, target=target))
                followed[step.part] = near
                continue
        out.append(step)
    return out, followed


def _within(error: tuple[float, float], tolerances: tuple[float, float]) -> bool:
    return error[0] <= tolerances[0] and error[1] <= tolerances[1]


def neighbours_at_goal(task, part: str) -> list[str]:
    """The parts of ``task`` within :data:`TOUCH_M` of ``part`` when every part is at its goal."""
    body = CollisionBody(task.part(part).mesh, padding=TOUCH_M)
    body.set_pose(task.part(part).goal)
    found = []
    for other in task.parts:
        world = CollisionWorld()
        if other.name != part:
            world.add(other.name, other.mesh, other.goal)
            if world.collides(body):
                found.append(other.name)
    return found


def common_shift(task, names: list[str], poses: dict, tolerances: tuple, at: np.ndarray) -> np.ndarray | None:
    """The displacement (4, 4, goal to now) the parts ``names`` share: each done (within
    ``tolerances`` of its goal at ``poses``) and moved more than :data:`MOVED_M`, all moving the
    pose ``at`` (4, 4) to within :data:`AGREE_M` / :data:`AGREE_RAD` of where the least displaced
    one's moves it; that one's, else None."""
    shifts = []
    for name in names:
        position, rotation = pose_error(poses[name], task.part(name).goal)
        if not (MOVED_M < position <= tolerances[0] and rotation <= tolerances[1]):
            return None
        shifts.append((round(position, 4), name, poses[name] @ np.linalg.inv(task.part(name).goal)))
    if not shifts:
        return None
    shifts.sort(key=lambda s: s[:2])
    first = shifts[0][2]
    for _position, _name, shift in shifts[1:]:
        position, rotation = pose_error(shift @ at, first @ at)
        if position > AGREE_M or rotation > AGREE_RAD:
            return None
    return first
