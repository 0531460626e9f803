"""Timed arm segments re-checked as the simulator plays them: between the planned waypoints.

The planner checks collisions at the waypoints of a joint path (and joint-space moves at
:data:`arm_types.JOINT_CHECK_STEP_RAD` on straight segments). A joint trajectory controller, and
:func:`sim_trajectory.sample_plan`, interpolates the timed waypoints with a cubic Hermite spline
(positions and velocities), which leaves the straight segments in between. These functions
sample that spline at the same resolution and check every sample with the planner's checker,
the carried part posed by forward kinematics of the holding arm. A one-arm carry is also timed
so that the simulator's grasp holds: the load of gravity and of the part's accelerations along
the played trajectory stays within :data:`grasp_load.MAX_CARRY_UTILISATION` of what the pads
hold, else the carry is slowed down; a two-arm carry likewise, the load shared by the two
grippers (:func:`grasp_load.pair_carry_utilisation`). Units: rad, m, s.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning.arm_types import JOINT_CHECK_STEP_RAD, Failure, timed_segment
from pr2_assembly.arm_planning.grasp_load import (
    MAX_CARRY_UTILISATION,
    carry_utilisation,
    pair_carry_utilisation,
)
from pr2_assembly.arm_planning.timing import hermite_between, sample_uniform
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot.arm_collision import CarriedPart

LOAD_SAMPLE_S = 0.01
"""Sampling of a carry for its accelerations (the simulator filters grasp loads over 0.02 s)."""
SLOWER_CARRIES = (1.0, 0.5, 0.25)
"""Acceleration scalings tried in turn for a carry that would overload its grasp."""
CHORD_TOLERANCE_RAD = 1e-3
"""A spline sample this close (rad) to its segment's straight chord is on the chord, as checked."""


def _split(x: np.ndarray, sides) -> dict:
    return {side: x[7 * i : 7 * (i + 1)] for i, side in enumerate(sides)}


def interpolation_hit(
    ctx,
    trajectory,
    sides,
    gaps: dict,
    carried=None,
    max_step=JOINT_CHECK_STEP_RAD,
    chords_checked=False,
    touching=None,
) -> str:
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
    chords_checked : bool
        The straight segments between the waypoints were checked at ``max_step`` already (a
        joint-space move): samples on them are skipped, only the bulges at corners are checked.
    touching : str, optional
        A resting part the fingers may touch (a squeeze's pads pressing on it).
    """
    positions, segment = hermite_between(trajectory, max_step)
    if chords_checked and len(positions):
        off = _off_chord(positions, trajectory.positions[segment], trajectory.positions[segment + 1])
        positions, segment = positions[off], segment[off]
    for x, k in zip(positions, segment):
        q = _split(x, sides)
        hit = ctx.checker.check(
            {s: (q[s], gaps[s]) for s in sides}, carried(q) if carried else None, touching
        )
        if hit:
            return f"{hit} between waypoints {k} and {k + 1}"
    return ""


def _off_chord(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mask (M,) of samples ``x`` (M, J) farther than :data:`CHORD_TOLERANCE_RAD` (max over joints)
    from the straight segment ``a`` -> ``b`` (M, J each) they lie between."""
    d = b - a
    t = np.clip(np.sum((x - a) * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0.0, 1.0)
    return np.max(np.abs(x - (a + t[:, None] * d)), axis=1) > CHORD_TOLERANCE_RAD


def carried_by_fk(ctx, name: str, torso: np.ndarray, grasps: dict, sides) -> callable:
    """``{side: q} -> CarriedPart``: the part where the first holder's gripper has it."""
    side = sides[0]
    part_in_tool = invert(grasps[side].tool_in_part)
    kin = ctx.kin[side]
    return lambda q: CarriedPart(name, torso @ kin.fk(q[side]) @ part_in_tool, tuple(sides))


def check_segment(
    ctx, segment, gaps: dict, carried=None, label: str = "", chords_checked: bool = False, touching=None
) -> Failure | None:
    """A Failure when the timed ``segment`` (arm_types.MotionSegment) collides between waypoints
    (``touching``: a resting part the fingers may touch)."""
    trajectory = segment.trajectory
    hit = interpolation_hit(
        ctx, trajectory, segment.arms, gaps, carried, chords_checked=chords_checked, touching=touching
    )
    if not hit:
        return None
    reason = f"{segment.kind} as interpolated: {hit}"
    return Failure(ErrorCode.ARM_COLLISION, reason, segment.kind, -1, label)


def checked_motion(
    ctx, kind: str, sides, path, scaling, gaps: dict, gripper=(), label: str = "", chords_checked=False
):
    """The timed segment of a joint path (N, 7 * sides), or a Failure if it collides as played.

    ``chords_checked``: the path's straight segments are collision-free at the check step (a
    joint-space move from :func:`joint_moves.joint_move`).
    """
    segment = timed_segment(kind, sides, path, scaling, gripper)
    return check_segment(ctx, segment, gaps, label=label, chords_checked=chords_checked) or segment


def carry_load(ctx, part, grasps: dict, torso: np.ndarray, segment) -> float:
    """Largest grasp load ratio of a one- or two-arm carry ``segment`` as the controller plays
    it (``grasps``: side -> grasp, right first; the part posed by the first arm's FK)."""
    times, q = sample_uniform(segment.trajectory, LOAD_SAMPLE_S)
    if len(times) < 3:
        return 0.0
    side, grasp = next(iter(grasps.items()))
    kin = ctx.kin[side]
    tools = np.stack([torso @ kin.fk(x) for x in q[:, :7]])
    if len(grasps) == 1:
        return carry_utilisation(part, grasp, times, tools)
    return pair_carry_utilisation(part, grasps, times, tools @ invert(grasp.tool_in_part))


def holdable_carry(ctx, torso: np.ndarray, part, cand, path: np.ndarray, scaling):
    """The timed carry, slowed until one gripper holds the part, and checked as played; or a Failure.

    Parameters
    ----------
    cand : grasp_choice.Candidate
        Side -> grasp (right first); two arms share the load.
    path : (N, 7 * sides) ndarray
    scaling : (float, float)
        Velocity and acceleration scaling in (0, 1].
    """
    sides = cand.sides
    for factor in SLOWER_CARRIES:
        segment = timed_segment("carry", sides, path, (scaling[0], scaling[1] * factor))
        load = carry_load(ctx, part, {s: cand.grasps[s] for s in sides}, torso, segment)
        if load <= MAX_CARRY_UTILISATION:
            holding = carried_by_fk(ctx, part.name, torso, cand.grasps, sides)
            widths = {s: g.width for s, g in cand.grasps.items()}
            return check_segment(ctx, segment, widths, holding, cand.label) or segment
    reason = f"grasp {cand.label} would slip: load {load:.2f} x what the pads hold, even slowed down"
    return Failure(ErrorCode.SLIPPED, reason, "carry", -1, cand.label)
