"""Object planning (paper IV.C): a collision-free SE(3) path for each step of a task plan.

Entry: :func:`plan` ``(task, steps, *, planner, time_budget_s, seed) -> ObjectPlan``: a straight
depart, an OMPL transfer (:mod:`.se3_planning`) and a straight insert (:mod:`.object_lines`),
with FCL probes of the moving part (:mod:`.part_probe`); for the PR2, the transfer keeps the
carrying wrist in reach (:mod:`.reachability`) and is checked with the arm planner's IK and
collision model (:mod:`.carry_check`, :mod:`.joint_transfer`). :class:`Scene` and
:func:`approach_clear` answer the benchmark's "is this insertion direction free?",
:func:`start_check` and :func:`start_blockers` a recovery's "may a path start from this pose?";
:func:`carriers` (grasp/arm choices that can hold a part at given poses) and :class:`ArmScene` (their
arm collisions, approach and retreat) serve base placement.
"""

from pr2_assembly.object_planning.carry_check import ArmScene
from pr2_assembly.object_planning.object_planner import Scene, approach_clear, plan
from pr2_assembly.object_planning.reachability import (
    BIN_M,
    PLANNING_MARGINS_M,
    Carrier,
    carriers,
    wrist_reach,
)
from pr2_assembly.object_planning.scale import MIN_DEPART_M, MIN_INSERT_M, Lengths, lengths_for
from pr2_assembly.object_planning.se3_planning import make_space, quat_matrix, resolution_fraction
from pr2_assembly.object_planning.start_pose import start_blockers, start_check

__all__ = [
    "BIN_M",
    "MIN_DEPART_M",
    "MIN_INSERT_M",
    "PLANNING_MARGINS_M",
    "ArmScene",
    "Carrier",
    "Lengths",
    "Scene",
    "approach_clear",
    "carriers",
    "lengths_for",
    "make_space",
    "plan",
    "quat_matrix",
    "resolution_fraction",
    "start_blockers",
    "start_check",
    "wrist_reach",
]
