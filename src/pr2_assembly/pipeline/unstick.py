"""Contacts in a recovery: lift a part out of one, seat a part where its neighbours are now.

A part the physics left against a neighbour rests a little *into* it: ODE's soft contacts let
bodies sink about a millimetre, and a leg let go 20 mm off its socket leans into the seat's
hole. The object planner checks a path's start with the part shrunk by the contact tolerance
(0.3 mm), so from the simulated pose it finds "start pose is in collision", and the task
planner's box model calls the part "buried or walled in". A hand picking the part up would
lift it out of that contact first. :func:`free_poses` does the same with a general rule: each
part off its goal whose pose fails the object planner's own start check is moved by the
smallest of :data:`LIFTS_M`, straight up, else up and sideways along one of
:data:`HEADINGS` directions, that passes the check (the other parts where they lie). Only a
recovery uses it, after the plan from the simulated poses failed on such a contact.

The other way round, a part within the run's tolerances of its goal counts as done, but it
may sit a few mm off (a knock moved the bottom board 7 mm), and its neighbour's goal then
overlaps it: "target pose is in collision". A person would seat the neighbour against the
board where it is. :func:`follow_neighbours` moves such a step's target by the displacement
(goal to now) of a done part it touches, when that frees it. Units: m.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.model.geometry import pose_error
from pr2_assembly.object_planning import Scene, start_blockers, start_check

LIFTS_M = (0.001, 0.002, 0.003, 0.005, 0.008, 0.012, 0.02)  # ODE sinks ~1 mm; a lean more
START_SIGN = "start pose is in collision"  # the object planner refusing a path's start
HEADINGS = 8  # sideways directions tried with each lift (45 deg apart, as a 45 deg slope up)


def offsets(lifts=LIFTS_M, headings: int = HEADINGS) -> list[np.ndarray]:
    """Candidate moves (3,) in the order tried: per lift, straight up, then up and sideways."""
    out = []
    for lift in lifts:
        out.append(np.array([0.0, 0.0, lift]))
        for k in range(headings):
            angle = 2.0 * np.pi * k / headings
            out.append(np.array([lift * np.cos(angle), lift * np.sin(angle), lift]))
    return out


def free_poses(task, poses: dict, tolerances: tuple[float, float]) -> tuple[dict, dict]:
    """``(poses, lifted)``: ``poses`` with each part off its goal (outside ``tolerances``: m,
    rad) that touches something lifted to the nearest free pose of :func:`offsets`, and
    ``{part: mm moved}`` of those (a part with no free pose within reach stays and is not
    listed). Parts at their goal are left: the planner treats them as placed there."""
    scene, out, lifted = None, dict(poses), {}
    for part in task.parts:
        position, rotation = pose_error(poses[part.name], part.goal)
        if position <= tolerances[0] and rotation <= tolerances[1]:
            continue
        scene = scene or Scene(task)
        pose = nearest_free(scene, out, part.name)
        if pose is not None and not np.array_equal(pose, out[part.name]):
            moved = float(np.linalg.norm(pose[:3, 3] - out[part.name][:3, 3]))
            out[part.name], lifted[part.name] = pose, round(moved * 1000.0, 1)
    return out, lifted


def lift_first(task, poses: dict, tolerances: tuple[float, float], why: str) -> bool:
    """Whether a failed replan's re-grasps should wait for the lift: ``why`` is the object
    planner refusing a part's start (:data:`START_SIGN`), and :func:`free_poses` lifts some part
    out of contact. Every re-grasp keeps that start, so each would fail on it again; the replan
    from the lifted poses tries them once, from a start that passes."""
    return START_SIGN in why and bool(free_poses(task, poses, tolerances)[1])


def nearest_free(scene, poses: dict, part: str) -> np.ndarray | None:
    """``poses[part]`` (4, 4) if the object planner's start check passes there, else the first
    of :func:`offsets` applied to it that passes, else None."""
    free, here = start_check(scene, poses, part), poses[part]
    if free(here):
        return here
    for offset in offsets():
        pose = here.copy()
        pose[:3, 3] += offset
        if free(pose):
            return pose
    return None


def follow_neighbours(task, steps, poses: dict, tolerances: tuple[float, float]) -> tuple[list, dict]:
    """``(steps, followed)``: each step whose target fails the start check among the parts at
    ``poses`` is retargeted by the displacement (its goal to ``poses``) of the first done part
    (within ``tolerances`` of its goal, but off it) that frees it: those it touches first, then
    by the least displacement and by name; ``followed`` is ``{part: the done part it follows}``."""
    done = _done_but_off(task, poses, tolerances)
    scene, out, followed, poses = Scene(task) if done else None, [], {}, dict(poses)
    for step in steps:
        target = step.target
        blockers = start_blockers(scene, poses, step.part)(target) if done else set()
        if blockers:
            free = start_check(scene, poses, step.part)
            ranked = sorted(done, key=lambda d: d[0] not in blockers)  # stable: keeps the order
            for name, shift in ranked:
                if name != step.part and free(shift @ target):
                    target, followed[step.part] = shift @ target, name
                    done.append((step.part, shift))  # a later step may sit on it
                    break
        poses[step.part] = target  # placed there for the steps after it, as the planner sees it
        out.append(step if target is step.target else dataclasses.replace(step, target=target))
    return out, followed


def _done_but_off(task, poses: dict, tolerances: tuple[float, float]) -> list:
    """``[(part, displacement (4, 4) from its goal to where it is)]`` of the parts within
    ``tolerances`` of their goal but more than 0.5 mm off it, the least displaced first."""
    found = []
    for part in task.parts:
        position, rotation = pose_error(poses[part.name], part.goal)
        if 5e-4 < position <= tolerances[0] and rotation <= tolerances[1]:
            shift = poses[part.name] @ np.linalg.inv(part.goal)
            found.append((round(position, 4), part.name, shift))
    return [(name, shift) for _, name, shift in sorted(found, key=lambda f: f[:2])]
