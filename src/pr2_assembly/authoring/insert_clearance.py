"""The held gripper at a part's goal: what the arm planner checks as it carries the part in.

The arm planner follows the part path with the gripper closed on the grasp (finger gap = the
grasp's width) and checks the planners' whole gripper model (padded primitives and the PR2
meshes) at every waypoint against all but the held part: the surface and the parts placed
before it in the build order, which may stand higher than it (a cabinet's top slid in over its
two doors). The layout's reach model checks the open gripper at the goal and the pre-grasp
against the parts lower than it. So a hold passes here only when, in addition, the held
gripper misses the parts placed before it (:func:`.assembly_placement.built_before`) at the
goal, the path's last waypoint. The straight insert before it is not checked: its line (the
object planner's hover height, a set-down short of the goal, its length) is the object
planner's to choose (see docs/furniture_bench.md). Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

from functools import lru_cache

import fcl
import numpy as np

from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool

BACKS_M = (0.0,)  # m back along the insertion: the goal alone (see the module's docstring)


@lru_cache(maxsize=16)
def planners_gripper(width: float) -> list:
    """The planners' whole gripper model (padded primitives and meshes) ``width`` (m) open:
    ``[(FCL geometry, (4, 4) pose in the tool)]``."""
    return gripper_shapes_in_tool(width, meshes=True)


def insert_hit(hold, goal: np.ndarray, direction: np.ndarray, obstruction) -> str:
    """``""`` when every grasp of ``hold``, held closed, misses ``obstruction`` with the part
    at ``goal`` and backed along unit ``direction`` (the insertion, (3,)) by each of
    :data:`BACKS_M`; else which gripper hits what, and how far out."""
    for side, grasp in hold.grasps:
        shapes = planners_gripper(round(float(grasp.width), 4))
        for back in BACKS_M:
            tool = goal @ grasp.tool_in_part
            tool[:3, 3] -= back * np.asarray(direction, dtype=float)
            frames = [tool @ offset for _, offset in shapes]
            objects = [
                fcl.CollisionObject(g, fcl.Transform(f[:3, :3], f[:3, 3]))
                for (g, _), f in zip(shapes, frames)
            ]
            if obstruction.hits(objects):
                hit = obstruction.first_hit(objects) if obstruction.owner else ""
                where = f"{back * 100:.0f} cm out" if back else "at the goal"
                closed = f"closed to {grasp.width * 1000:.1f} mm"
                return f"{side} gripper, {closed}, hits {hit or 'something'} {where}"
    return ""


def inserting_holds(holds: list, goal: np.ndarray, direction: np.ndarray, obstruction) -> list:
    """``holds`` whose held grippers miss ``obstruction`` (:func:`insert_hit`):
    the layout's ``keep`` test at a goal (:func:`.task_layout.pick_options`)."""
    return [h for h in holds if not insert_hit(h, goal, direction, obstruction)]
