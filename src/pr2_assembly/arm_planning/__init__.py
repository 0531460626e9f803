"""Arm planning (paper IV.D): the arm motions that carry each part along its path.

Entry: :func:`plan` ``(task, steps, paths, **options) -> ArmPlan``: grasps (:mod:`.grasps`), IK
along the tool paths with nearest-branch continuity (:mod:`.arm_paths`), joint-space moves,
timing within the PR2's limits (:mod:`.timing`), and the played trajectory re-checked for
collisions and grip load (:mod:`.arm_verify`, :mod:`.grasp_load`). The result types
(:class:`ArmPlan`, :class:`MotionSegment`, ...) are what the simulator executes.

Object planning checks its part paths with this room's own IK following and approach/retreat
(:func:`follow_path`, :func:`escape`, ...), so that a path it accepts is one this planner can run.
"""

from pr2_assembly.arm_planning.arm_paths import ArmContext, densify_path, escape, release_escape
from pr2_assembly.arm_planning.arm_planner import plan
from pr2_assembly.arm_planning.arm_types import (
    CALL_BUDGET_S,
    DEFAULT_MAX_JOINT_STEP_RAD,
    GRIPPER_ACTION_S,
    PRE_GRASP_DISTANCE_M,
    ArmPlan,
    GripperCommand,
    MotionSegment,
    StepMotion,
)
from pr2_assembly.arm_planning.grasp_choice import candidates
from pr2_assembly.arm_planning.grasp_clearance import scene_clearance
from pr2_assembly.arm_planning.grasp_load import (
    MAX_CARRY_UTILISATION,
    carry_utilisation,
    one_arm_can_hold,
    pair_can_hold,
)
from pr2_assembly.arm_planning.grasps import MAX_PROPOSAL_WIDTH_M, propose_grasps, proposed_grasps
from pr2_assembly.arm_planning.ik_follow import (
    PathCheck,
    approach_followed,
    continuous_track,
    first_solutions,
    follow_path,
    kinematics,
    longest_track,
)
from pr2_assembly.arm_planning.push_hook import hook_grasp, hook_pushers
from pr2_assembly.arm_planning.push_motion import (
    HOME_PUSHERS,
    PITCHES_RAD,
    PRE_PUSH_M,
    PUSHERS,
    ROLLS_RAD,
    follow_tools,
    push_grasp,
    push_poses,
    tool_line,
)
from pr2_assembly.arm_planning.push_plan import plan_push
from pr2_assembly.arm_planning.redundancy import resolve, resolved_carry
from pr2_assembly.arm_planning.squeeze import (
    Squeeze,
    SqueezeCarry,
    pad_of,
    pad_tool,
    pressed,
    squeeze_carries,
    squeeze_depth_m,
    squeeze_force_n,
    squeeze_grasps,
    squeeze_proposals,
)
from pr2_assembly.arm_planning.squeeze_step import held_squeeze, hold_carry, squeeze_escape, squeezed
from pr2_assembly.arm_planning.timing import JointTrajectory, time_parameterize

__all__ = [
    "CALL_BUDGET_S",
    "DEFAULT_MAX_JOINT_STEP_RAD",
    "GRIPPER_ACTION_S",
    "HOME_PUSHERS",
    "MAX_CARRY_UTILISATION",
    "MAX_PROPOSAL_WIDTH_M",
    "PITCHES_RAD",
    "PRE_GRASP_DISTANCE_M",
    "PRE_PUSH_M",
    "PUSHERS",
    "ROLLS_RAD",
    "ArmContext",
    "ArmPlan",
    "GripperCommand",
    "JointTrajectory",
    "MotionSegment",
    "PathCheck",
    "Squeeze",
    "SqueezeCarry",
    "StepMotion",
    "approach_followed",
    "candidates",
    "carry_utilisation",
    "continuous_track",
    "densify_path",
    "escape",
    "first_solutions",
    "follow_path",
    "follow_tools",
    "held_squeeze",
    "hold_carry",
    "hook_grasp",
    "hook_pushers",
    "kinematics",
    "longest_track",
    "one_arm_can_hold",
    "pad_of",
    "pad_tool",
    "pair_can_hold",
    "plan",
    "plan_push",
    "pressed",
    "propose_grasps",
    "proposed_grasps",
    "push_grasp",
    "push_poses",
    "release_escape",
    "resolve",
    "resolved_carry",
    "scene_clearance",
    "squeeze_carries",
    "squeeze_depth_m",
    "squeeze_escape",
    "squeeze_force_n",
    "squeeze_grasps",
    "squeeze_proposals",
    "squeezed",
    "time_parameterize",
    "tool_line",
]
