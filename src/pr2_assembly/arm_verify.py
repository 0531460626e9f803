"""Timed arm segments re-checked as the simulator plays them: between the planned waypoints.

The planner checks collisions at the waypoints of a joint path (and joint-space moves at
:data:`arm_types.JOINT_CHECK_STEP_RAD` on straight segments). A joint trajectory controller, and
:func:`sim_trajectory.sample_plan`, interpolates the timed waypoints with a cubic Hermite spline
(positions and velocities), which leaves the straight segments in between. These functions
sample that spline at the same resolution and check every sample with the planner's checker,
the carried part posed by forward kinematics of the holding arm. Units: rad, m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_collision import CarriedPart
from pr2_assembly.arm_types import JOINT_CHECK_STEP_RAD, Failure
from pr2_assembly.errors import ErrorCode
from pr2_assembly.geometry import invert
from pr2_assembly.timing import hermite_between


def _split(x: np.ndarray, sides) -> dict:
    return {side: x[7 * i : 7 * (i + 1)] for i, side in enumerate(sides)}


def interpolation_hit(ctx, trajectory, sides, gaps: dict, carried=None, max_step=JOINT_CHECK_STEP_RAD) -> str:
    """First collision on the spline between the waypoints of ``trajectory``, as text ("" if none).

    Parameters
    ----------
    ctx : arm_paths.ArmContext
        Its checker holds the scene and the static arms of the segment.
    trajectory : timing.JointTrajectory
        Columns of ``sides`` (7 each, right first).
    gaps : dict of str -> float
        Finger openings (m) during the segment.
    carried : callable, optional
        ``{side: (7,) q} -> CarriedPart`` for a carry.
    """
    positions, segment = hermite_between(trajectory, max_step)
    for x, k in zip(positions, segment):
        q = _split(x, sides)
        hit = ctx.checker.check({s: (q[s], gaps[s]) for s in sides}, carried(q) if carried else None)
        if hit:
            return f"{hit} between waypoints {k} and {k + 1}"
    return ""


def carried_by_fk(ctx, name: str, torso: np.ndarray, grasps: dict, sides) -> callable:
    """``{side: q} -> CarriedPart``: the part where the first holder's gripper has it."""
    side = sides[0]
    part_in_tool = invert(grasps[side].tool_in_part)
    kin = ctx.kin[side]
    return lambda q: CarriedPart(name, torso @ kin.fk(q[side]) @ part_in_tool, tuple(sides))


def check_segment(ctx, segment, gaps: dict, carried=None, label: str = "") -> Failure | None:
    """A Failure when the timed ``segment`` (arm_types.MotionSegment) collides between waypoints."""
    hit = interpolation_hit(ctx, segment.trajectory, segment.arms, gaps, carried)
    if not hit:
        return None
    reason = f"{segment.kind} as interpolated: {hit}"
    return Failure(ErrorCode.ARM_COLLISION, reason, segment.kind, -1, label)
