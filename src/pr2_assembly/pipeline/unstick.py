"""Lift a part out of contact before a recovery plans it from where it lies.

A part the physics left against a neighbour rests a little *into* it: ODE's soft contacts let
bodies sink about a millimetre, and a leg let go 20 mm off its socket leans into the seat's
hole. The object planner checks a path's start with the part shrunk by the contact tolerance
(0.3 mm), so from the simulated pose it finds "start pose is in collision", and the task
planner's box model calls the part "buried or walled in". A hand picking the part up would
lift it out of that contact first. :func:`free_poses` does the same with a general rule: each
part off its goal whose pose fails the object planner's own start check is moved by the
smallest of :data:`LIFTS_M`, straight up, else up and sideways along one of
:data:`HEADINGS` directions, that passes the check (the other parts where they lie). Only a
recovery uses it, after the plan from the simulated poses failed on such a contact. Units: m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.geometry import pose_error
from pr2_assembly.object_planning import Scene, start_check

LIFTS_M = (0.001, 0.002, 0.003, 0.005, 0.008, 0.012, 0.02)  # ODE sinks ~1 mm; a lean more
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
