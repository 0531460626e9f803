"""Screening automatic grasp proposals against the scene before any arm is planned for them.

A proposal on the part's mesh (:func:`grasps.proposed_grasps`) only knows the part: lying flat
on the table, a panel gets proposals whose fingers go into the table. Each proposal's open
gripper, and its approach / retreat line (9 cm back along the tool's -x), is checked at the pick
(the part at its start, the other parts where they stand) and at the place (the part at its
target, its placed neighbours around it) against the arm checker's world. Listed grasps are the
user's and are not screened.
"""

from __future__ import annotations

import fcl
import numpy as np

from pr2_assembly.arm_planning.grasps import APPROACH_CLEARANCE_M, proposed_grasps
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool

BACK_OFFS_M = (0.0, 0.045, 0.09)  # along -approach: the grasp pose and the approach/retreat line


def scene_clearance(world, part_name: str, grasp, places, padded: bool = False) -> str:
    """``""`` when the open gripper of ``grasp`` misses ``world`` (minus the part) at every pose
    of ``places`` = ``[(label, part pose (4, 4)), ...]``, else why not (one line); ``padded``:
    with the arm checker's padded fingertips."""
    shapes = gripper_shapes_in_tool(min(grasp.width + APPROACH_CLEARANCE_M, 0.09), padded=padded)
    for label, part_pose in places:
        tool = part_pose @ grasp.tool_in_part
        for back in BACK_OFFS_M:
            pose = tool.copy()
            pose[:3, 3] -= back * tool[:3, 0]
            hit = _first_hit(world, part_name, shapes, pose)
            if hit:
                where = "" if back == 0.0 else f" {back * 100:.1f} cm back on the approach"
                return f"{grasp.name} at {label}{where}: the gripper hits {hit}"
    return ""


def _first_hit(world, part_name: str, shapes, tool: np.ndarray) -> str:
    for geometry, in_tool in shapes:
        frame = tool @ in_tool
        obj = fcl.CollisionObject(geometry, fcl.Transform(frame[:3, :3], frame[:3, 3]))
        for name in world.names:
            if name == part_name:
                continue
            for other in world.body(name).objects:
                if fcl.collide(obj, other, fcl.CollisionRequest(), fcl.CollisionResult()):
                    return name
    return ""


def grasp_sets(part, dense: np.ndarray, seed: int, world, rejected: list):
    """The listed grasps, then (if they all fail, or none is listed) the proposals that clear the
    scene at pick (``dense[0]``) and place (``dense[-1]``); appends why others were dropped."""
    if part.grasps:
        yield part.grasps
    kept = []
    places = [("pick", dense[0]), ("place", dense[-1])]
    for grasp in proposed_grasps(part, dense[0], seed):
        reason = scene_clearance(world, part.name, grasp, places)
        if reason:
            rejected.append(reason)
        else:
            kept.append(grasp)
    yield tuple(kept)


def rejection_note(rejected: list[str]) -> str:
    """``"; N proposal(s) rejected ... (best: ...)"`` (the best-ranked rejected one), or ``""``."""
    if not rejected:
        return ""
    return f"; {len(rejected)} proposal(s) rejected against the scene (best: {rejected[0]})"
