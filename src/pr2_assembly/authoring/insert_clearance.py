"""The held gripper at a part's goal: what the arm planner checks as it carries the part in.

The arm planner follows the part path with the gripper closed on the grasp (finger gap = the
grasp's width) and checks the planners' whole gripper model (padded primitives and the PR2
meshes) at every waypoint against all but the held part: the surface and the parts placed
before it in the build order, which may stand higher than it (a cabinet's top slid in over its
two doors). The layout's reach model checks the open gripper (its padded primitives) at the goal
and the pre-grasp against the same parts (:func:`.assembly_placement.built_before`). So a hold
passes here only when, in addition, the held gripper, as the planners model it, misses them at
the goal, the path's last waypoint. The straight insert before it is not checked: its line (the
object planner's hover height, a set-down short of the goal, its length) is the object
planner's to choose (see docs/furniture_bench.md). Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np

# the planners' closed gripper (primitives and meshes), posed, and one cache of it per width
from pr2_assembly.authoring.push_release import _closed_gripper, _posed


def insert_hit(hold, goal: np.ndarray, obstruction) -> str:
    """``""`` when every grasp of ``hold``, closed to its width, misses ``obstruction`` with
    the part at ``goal`` (4, 4); else which gripper hits what there."""
    for side, grasp in hold.grasps:
        tool = goal @ grasp.tool_in_part
        placed = [_posed(g, tool @ offset) for g, offset in _closed_gripper(round(float(grasp.width), 4))]
        if obstruction.hits(placed):
            hit = obstruction.first_hit(placed) if obstruction.owner else ""
            closed = f"closed to {grasp.width * 1000:.1f} mm"
            return f"{side} gripper, {closed}, hits {hit or 'something'} at the goal"
    return ""


def inserting_holds(holds: list, goal: np.ndarray, obstruction) -> list:
    """``holds`` whose held grippers miss ``obstruction`` at ``goal`` (:func:`insert_hit`):
    the layout's ``keep`` test at a goal (:func:`.task_layout.pick_options`)."""
    return [h for h in holds if not insert_hit(h, goal, obstruction)]
