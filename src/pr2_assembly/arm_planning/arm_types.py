"""Result types and constants of the arm planner (ROS-free; the lead converts them to messages).

A step's motion is a list of :class:`MotionSegment` run in order. A segment first sends its
gripper commands (and waits for them), then plays its trajectory. One trajectory holds the
joints of every arm the segment moves (right arm columns first), so two-arm carries stay in
step; :meth:`MotionSegment.per_arm` splits it into one ``trajectory_msgs/JointTrajectory`` per
arm. Units: m, rad, s, N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.arm_planning.timing import JointTrajectory, time_parameterize
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.robot.robot_model import arm_joint_names, moveit_joint_limits

SEGMENT_KINDS = ("move", "approach", "grasp", "carry", "release", "retreat", "push", "unfasten")
"""``unfasten``: no trajectory; the simulator undoes the held part's fastening (a recovery takes a
fastened part off again, :mod:`pr2_assembly.pipeline.unfasten`)."""

PRE_GRASP_DISTANCE_M = 0.09
"""Tool backed off this far along -tool x before the approach and after the release."""
CARTESIAN_STEP_M = 0.01
CARTESIAN_STEP_RAD = float(np.radians(2.0))
DEFAULT_MAX_JOINT_STEP_RAD = 0.25
"""Largest joint change between two waypoints; more means the IK jumped to another branch."""
CALL_BUDGET_S = 60.0
"""Work seconds (:mod:`pr2_assembly.model.work_clock`) of one whole arm planning call: no step
starts after it (the bookshelf's call: ~7 wall s on the reference machine)."""
JOINT_CHECK_STEP_RAD = 0.02
"""Collision-check resolution of joint-space moves (largest joint change between checks)."""
GRIPPER_ACTION_S = 1.0
"""Time allowed for a gripper command (0.09 m at the 0.2 m/s URDF limit takes 0.45 s)."""


@dataclass(frozen=True)
class GripperCommand:
    """A ``pr2_controllers_msgs/Pr2GripperCommand`` for one side: gap (m), max effort (N)."""

    side: str
    position_m: float
    max_effort_n: float


@dataclass(frozen=True, eq=False)
class MotionSegment:
    """One piece of a step's motion.

    Attributes
    ----------
    kind : str
        One of :data:`SEGMENT_KINDS`.
    arms : tuple of str
        Sides involved (``("right",)``, ``("left",)`` or ``("right", "left")``).
    trajectory : JointTrajectory or None
        Joints of all ``arms`` (right first); None for gripper-only segments.
    gripper : tuple of GripperCommand
        Sent before the trajectory starts.
    duration_s : float
        Trajectory duration, or :data:`GRIPPER_ACTION_S` for a gripper-only segment.
    """

    kind: str
    arms: tuple[str, ...]
    trajectory: JointTrajectory | None
    gripper: tuple[GripperCommand, ...] = ()
    duration_s: float = 0.0

    def per_arm(self) -> dict[str, JointTrajectory]:
        """Side -> trajectory of that arm's 7 joints (same times)."""
        if self.trajectory is None:
            return {}
        return {side: self.trajectory.columns(arm_joint_names(side)) for side in self.arms}


@dataclass(frozen=True, eq=False)
class StepMotion:
    """The motion of one step: which arms and grasps, and the segments in order.

    ``grasps`` holds the :class:`pr2_assembly.model.task.Grasp` objects used (one per arm, same order
    as ``arms``); their ``tool_in_part`` is the part -> grasp transform to broadcast, also for
    grasps proposed on the mesh (named ``auto_<k>``) that the task folder does not list.
    ``waypoint_count`` is the number of carry waypoints (the densified part path).
    """

    part: str
    arms: tuple[str, ...]
    grasp_names: tuple[str, ...]
    segments: tuple[MotionSegment, ...]
    waypoint_count: int
    planning_time_s: float = 0.0
    grasps: tuple = ()

    @property
    def duration_s(self) -> float:
        """Total time of the segments (s)."""
        return float(sum(segment.duration_s for segment in self.segments))


@dataclass(frozen=True, eq=False)
class ArmPlan:
    """Arm motions for every step (plus a final return home), or the first failure.

    ``failed_waypoint`` is the index into the failing step's ``PartPath.poses`` (-1 when the
    failure is not tied to a waypoint, e.g. a joint-space move).
    """

    success: bool
    message: str
    error_code: ErrorCode
    motions: tuple[StepMotion, ...] = ()
    failed_part: str = ""
    failed_waypoint: int = -1
    planning_time_s: float = 0.0
    final_positions: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Failure:
    """Why a candidate failed: code, text, phase and waypoint index into the part path."""

    code: ErrorCode
    reason: str
    phase: str
    waypoint: int
    label: str = ""


def timed_segment(kind: str, sides, path: np.ndarray, scaling=(1.0, 1.0), gripper=()) -> MotionSegment:
    """A segment whose joint path (N, 7 * sides) is timed inside the MoveIt PR2 limits.

    ``scaling`` is (velocity, acceleration) in (0, 1]; gripper commands run before the motion.
    """
    names = tuple(n for s in sides for n in arm_joint_names(s))
    limits = np.array([moveit_joint_limits(n) for n in names])
    trajectory = time_parameterize(
        path,
        limits[:, 0],
        limits[:, 1],
        velocity_scaling=scaling[0],
        acceleration_scaling=scaling[1],
        joint_names=names,
    )
    return MotionSegment(kind, tuple(sides), trajectory, tuple(gripper), trajectory.duration)


def gripper_segment(kind: str, commands) -> MotionSegment:
    """A gripper-only segment ('grasp' or 'release') lasting :data:`GRIPPER_ACTION_S`."""
    commands = tuple(commands)
    return MotionSegment(kind, tuple(c.side for c in commands), None, commands, GRIPPER_ACTION_S)
