"""Arm planning (the paper's IV.D): the arm motion of every step of an assembly plan.

For each step the part path is densified (1 cm / 2 deg) and turned into gripper tool paths
(part pose @ grasp, in torso_lift_link). Candidates are tried in order: the part's grasps with
the arm on the part's side, then the other arm, then two-arm grasp pairs; grasps that one
gripper cannot hold (gravity torque, :func:`grasps.one_arm_can_hold`) go straight to pairs.
A candidate works when IK holds at every waypoint with bounded joint steps and the arms (with
the part attached) are collision-free (where the nearest IK fails, a one-arm carry has its
free joint resolved along the path: :mod:`.candidate_carry`); then the step is: joint-space
move to the pre-grasp (gripper opening), Cartesian approach, close, carry, open, Cartesian
retreat. Every timed
segment is checked again between its waypoints as the controller interpolates them, and a
one-arm carry is slowed until the grasp holds the part's accelerations (:mod:`arm_verify`).
Idle arms that are away from HOME are parked first, and after the last step every arm returns
HOME. Failures are return values naming the part, the phase and the path waypoint.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from pr2_assembly.arm_planning import joint_moves
from pr2_assembly.arm_planning.arm_paths import ArmContext, densify_path, part_pose_reachable
from pr2_assembly.arm_planning.arm_types import (
    CALL_BUDGET_S,
    DEFAULT_MAX_JOINT_STEP_RAD,
    ArmPlan,
    Failure,
    MotionSegment,
    StepMotion,
    gripper_segment,
)
from pr2_assembly.arm_planning.arm_verify import checked_motion, holdable_carry
from pr2_assembly.arm_planning.candidate_carry import carry_and_approach, resolved_and_approach
from pr2_assembly.arm_planning.grasp_choice import Candidate, candidates
from pr2_assembly.arm_planning.grasp_clearance import grasp_sets, rejection_note
from pr2_assembly.arm_planning.grasps import gripper_commands, release_commands
from pr2_assembly.arm_planning.held_carry import held_step
from pr2_assembly.arm_planning.held_carry import retreat as _retreat
from pr2_assembly.arm_planning.held_carry import set_static as _set_static
from pr2_assembly.arm_planning.held_carry import stack as _stack
from pr2_assembly.arm_planning.plan_report import best_failure, log_summary, motion_text, time_spent
from pr2_assembly.arm_planning.push_step import with_push
from pr2_assembly.arm_planning.squeeze_step import held_squeeze_step, squeeze_step, squeezed
from pr2_assembly.arm_planning.timing import check_scaling
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.plan_types import STAGE_BUILD
from pr2_assembly.robot.arm_collision import ArmCollisionChecker
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import HOME_POSITIONS, arm_joint_names, home

_LOG = logging.getLogger(__name__)

__all__ = ["make_planner", "part_pose_reachable", "plan", "plan_step"]


@dataclass(eq=False)
class _Planner:
    """Per-call state: task, kinematics, collision scene, arm state, timing settings;
    ``deadline``: work clock count (units) of the call budget's end (bounds the resolved carries)."""

    task: object
    ctx: ArmContext
    torso: np.ndarray
    velocity_scaling: float
    acceleration_scaling: float
    q: dict
    gap: dict
    seed: int = 0
    deadline: float | None = None


# ----------------------------------------------------------------------------- segments


def _scaling(planner: _Planner) -> tuple[float, float]:
    return planner.velocity_scaling, planner.acceleration_scaling


def _joint_segment(planner: _Planner, sides, goal: dict, gaps: dict, gripper=(), tries: int = 3):
    """A 'move' segment of ``sides`` from the current state to ``goal``, or a Failure.

    An RRT path whose timed spline cuts a corner into an obstacle is planned again (other seed).
    """
    _set_static(planner, sides)
    start = {s: planner.q[s] for s in sides}
    for attempt in range(tries):
        ctx = dataclasses.replace(planner.ctx, seed=planner.ctx.seed + 7919 * attempt)
        path, reason = joint_moves.joint_move(ctx, start, goal, gaps)
        if path is None:
            reason = f"joint-space move of the {'+'.join(sides)} arm: {reason}"
            return Failure(ErrorCode.ARM_COLLISION, reason, "move", -1)
        segment = checked_motion(
            planner.ctx, "move", sides, path, _scaling(planner), gaps, gripper, chords_checked=True
        )
        if not isinstance(segment, Failure):
            return segment
    return segment


def _park_idle(planner: _Planner, sides) -> list[MotionSegment] | Failure:
    """Move arms the step does not use back HOME when they are elsewhere."""
    segments = []
    for side in ARMS:
        if side in sides or np.max(np.abs(planner.q[side] - home(side))) < 1e-3:
            continue
        segment = _joint_segment(planner, (side,), {side: home(side)}, {side: planner.gap[side]})
        if isinstance(segment, Failure):
            return segment
        segments.append(segment)
        planner.q[side] = home(side)
    return segments


# ----------------------------------------------------------------------------- one candidate


def _timed(planner: _Planner, part, cand: Candidate, found, gaps: dict) -> list | Failure:
    """Approach and carry timed, and checked between their waypoints as the controller plays them."""
    carry_q, approach_q = found.carry, found.approach
    sides, ctx = cand.sides, planner.ctx
    approach = checked_motion(ctx, "approach", sides, _stack(approach_q, sides), _scaling(planner), gaps)
    if isinstance(approach, Failure):
        return dataclasses.replace(approach, label=cand.label)
    carry = holdable_carry(ctx, planner.torso, part, cand, _stack(carry_q, sides), _scaling(planner))
    return carry if isinstance(carry, Failure) else [approach, carry]


def _try_candidate(
    planner: _Planner, part, dense, source, cand: Candidate, hold=False, resolve=False, nearest=None
):
    """The segments of one step with this candidate (updates the arm state), or why it fails;
    ``hold``: stop after the carry, the part in hand (the pick half of pick, drive, place);
    ``resolve``: a one-arm carry the nearest IK does not carry has its free joint resolved;
    ``nearest`` (candidate -> Failure): the nearest-IK carries that failed, filled without
    ``resolve`` and read with it (the arm state is the same: not followed twice)."""
    sides = cand.sides
    parking = _park_idle(planner, sides)
    if isinstance(parking, Failure):
        return dataclasses.replace(parking, label=cand.label)
    _set_static(planner, sides)
    known = nearest.get(cand) if resolve and nearest is not None else None
    found = carry_and_approach(planner, part, dense, source, cand, hold, resolve, known)
    if isinstance(found, Failure):
        if not resolve and nearest is not None:
            nearest[cand] = found
        return found
    opened, closed = gripper_commands(cand.grasps)
    gaps = {c.side: c.position_m for c in opened}
    timed = _timed(planner, part, cand, found, gaps)
    if resolve and isinstance(timed, Failure) and timed.phase == "carry" and not found.resolved:
        again = resolved_and_approach(planner, part, dense, source, cand, hold)  # chords checked
        retimed = again if isinstance(again, Failure) else _timed(planner, part, cand, again, gaps)
        found, timed = (again, retimed) if not isinstance(retimed, Failure) else (found, timed)
    if isinstance(timed, Failure):
        return timed
    move = _joint_segment(planner, sides, {s: found.approach[s][0] for s in sides}, gaps, opened)
    if isinstance(move, Failure):
        return dataclasses.replace(move, label=cand.label)
    if hold:
        for s in sides:
            planner.q[s], planner.gap[s] = found.carry[s][-1].copy(), cand.grasps[s].width
        return [*parking, move, timed[0], gripper_segment("grasp", closed), timed[1]]
    backed = _retreat(planner, part, dense, source, cand, found.carry)
    if isinstance(backed, Failure):
        return backed
    retreat_q, let_go = backed
    retreat = checked_motion(
        planner.ctx, "retreat", sides, _stack(retreat_q, sides), _scaling(planner), let_go
    )
    if isinstance(retreat, Failure):
        planner.ctx.checker.set_part_pose(part.name, dense[0])
        return dataclasses.replace(retreat, label=cand.label)
    for s in sides:
        planner.q[s], planner.gap[s] = retreat_q[s][-1].copy(), let_go[s]
    grasp = gripper_segment("grasp", closed)
    release = gripper_segment("release", release_commands(cand.grasps, let_go))
    return [*parking, move, timed[0], grasp, timed[1], release, retreat]


# ----------------------------------------------------------------------------- steps and plans


def plan_step(planner: _Planner, step, path, hold: bool = False) -> StepMotion | Failure:
    """The motion of one step (updates the planner's arm state), or the most advanced failure;
    ``hold``: it ends with the part in hand (see :func:`_try_candidate`)."""
    started = time.monotonic()
    part = planner.task.part(step.part)
    if part.squeezes and not part.grasps:  # two closed grippers on opposite faces
        return squeeze_step(planner, part, path, _joint_segment, hold)
    dense, source = densify_path(path.poses)
    planner.ctx.checker.set_part_pose(part.name, dense[0])
    failures, unholdable, rejected, carried, nearest = [], [], [], [], {}
    for grasps in grasp_sets(part, dense, planner.seed, planner.ctx.checker.world, rejected):
        trials, notes = candidates(planner.task, part, grasps, dense)
        unholdable += notes
        for cand in (c for c in trials if not squeezed(part, c.grasps)):  # squeezes: below
            result = _trial(planner, part, (dense, source), cand, hold, started, nearest=nearest)
            if not isinstance(result, Failure):
                return result
            failures.append(result)
            carried += [cand] if len(cand.sides) == 1 and result.phase in ("carry", "approach") else []
    if part.squeezes:  # a part's listed grasps first, then its squeezes
        failures.append(squeeze_step(planner, part, path, _joint_segment, hold))
        if not isinstance(failures[-1], Failure):
            return failures[-1]
    for cand in carried:  # no choice works by the nearest IK: the free joint resolved
        result = _trial(planner, part, (dense, source), cand, hold, started, True, nearest)
        if not isinstance(result, Failure):
            return result
        failures.append(result)
    return best_failure(failures, unholdable, rejection_note(rejected))


def _trial(
    planner: _Planner,
    part,
    densified,
    cand: Candidate,
    hold: bool,
    started: float,
    resolve=False,
    nearest=None,
):
    """The StepMotion of one candidate, or its Failure (the arm state restored)."""
    saved = ({s: q.copy() for s, q in planner.q.items()}, dict(planner.gap))
    result = _try_candidate(planner, part, *densified, cand, hold, resolve, nearest)
    if not isinstance(result, Failure):
        chosen = tuple(cand.grasps[s] for s in cand.sides)
        names = tuple(g.name for g in chosen)
        return StepMotion(part.name, cand.sides, names, tuple(result), len(densified[0]),
                          time.monotonic() - started, chosen)  # fmt: skip
    planner.q, planner.gap = saved
    _LOG.debug("part %s: %s failed in %s at waypoint %d%s: %s", part.name, cand.label, result.phase,
               result.waypoint, " (resolved)" if resolve else "", result.reason)  # fmt: skip
    return result


def _start_state(start_q) -> dict:
    values = dict(HOME_POSITIONS)
    unknown = sorted(set(start_q or {}) - set(values))
    if unknown:
        raise RequestError(f"start_q has unknown joint {unknown[0]!r}")
    values.update({k: float(v) for k, v in (start_q or {}).items()})
    return {side: np.array([values[n] for n in arm_joint_names(side)]) for side in ARMS}


def make_planner(
    task,
    *,
    seed: int = 0,
    velocity_scaling: float = 1.0,
    acceleration_scaling: float = 1.0,
    max_joint_step_rad: float = DEFAULT_MAX_JOINT_STEP_RAD,
    start_q=None,
    time_budget_s: float = 5.0,
) -> _Planner:
    """The planner state for a task: scene at the initial part poses, arms at ``start_q``/HOME."""
    if not max_joint_step_rad > 0:
        raise RequestError(f"max_joint_step_rad must be positive, got {max_joint_step_rad!r}")
    torso = torso_pose(task)
    checker = ArmCollisionChecker.for_task(task)
    kin = {side: ArmKinematics(side) for side in ARMS}
    ctx = ArmContext(kin, checker, float(max_joint_step_rad), seed, time_budget_s)
    return _Planner(
        task,
        ctx,
        torso,
        check_scaling(velocity_scaling, "velocity_scaling"),
        check_scaling(acceleration_scaling, "acceleration_scaling"),
        _start_state(start_q),
        {side: 0.0 for side in ARMS},
        seed,
    )


def plan(task, steps, paths, **options) -> ArmPlan:
    """Arm motions for all steps, in order, ending with both arms HOME.

    Parameters
    ----------
    task : Task
    steps : sequence of Step
    paths : sequence of PartPath
        One per step, same order (``ObjectPlan.paths``).
    **options
        ``seed``, ``velocity_scaling`` and ``acceleration_scaling`` in (0, 1],
        ``max_joint_step_rad``, ``start_q`` (dict joint -> rad), ``time_budget_s`` (per OMPL
        query), as in :func:`make_planner`; ``call_budget_s``: no step starts after that long
        (work seconds, :mod:`pr2_assembly.model.work_clock`; the call's wall-clock safety cap is
        :func:`~pr2_assembly.model.work_clock.cap_for` of it);
        ``held`` (side -> Grasp): the first step's part is in hand already, the arms at
        ``start_q`` holding it; ``hold_last``: the last step ends with its part in hand (pick,
        drive, place: :mod:`.held_carry`).

    Returns
    -------
    ArmPlan
        ``success`` False with ``failed_part`` and ``failed_waypoint`` on the first step that
        has no feasible arm motion.

    Raises
    ------
    RequestError
        Scaling outside (0, 1], mismatched steps and paths, unknown joints in ``start_q``.
    WallCapError
        The call's wall-clock safety cap passed (``ErrorCode.TIMEOUT``; the run fails).
    """
    budget = float(options.pop("call_budget_s", CALL_BUDGET_S))
    with work_clock.capped_call(budget, "arm planning"):
        return _plan_steps(task, steps, paths, budget, options)


def _plan_steps(task, steps, paths, budget: float, options: dict) -> ArmPlan:
    """:func:`plan`'s steps in order; none starts once ``budget`` work seconds are spent."""
    started, work_started = time.monotonic(), work_clock.units()
    held, hold_last = options.pop("held", None), bool(options.pop("hold_last", False))
    _check_inputs(steps, paths)
    planner = make_planner(task, **options)
    planner.deadline = work_started + work_clock.units_for(budget)
    motions = []
    for k, (step, path) in enumerate(zip(steps, paths)):
        work_clock.check_wall()
        late = work_clock.spent_s(work_started) > budget  # the budget bounds the call, not only one query
        last = hold_last and k == len(steps) - 1
        result = (
            time_spent(budget)
            if late
            else held_squeeze_step(planner, step, path, held)
            if held and k == 0 and squeezed(task.part(step.part), held)
            else held_step(planner, step, path, held)
            if held and k == 0
            else plan_step(planner, step, path, last)
        )
        pushed = task.part(step.part).push is not None and step.stage == STAGE_BUILD and not last
        if pushed and not isinstance(result, Failure):
            result = with_push(planner, task.part(step.part), path, result, _joint_segment, _set_static)
        if isinstance(result, Failure):
            message = f"part {step.part} (step {k + 1}/{len(steps)}): {result.reason}"
            _LOG.warning(message)
            elapsed = time.monotonic() - started
            return ArmPlan(False, message, result.code, tuple(motions), step.part, result.waypoint, elapsed)
        _LOG.info("arm plan step %d/%d: %s with %s %s, %.1f s of motion, planned in %.2f s", k + 1,
                  len(steps), step.part, "+".join(result.arms), "+".join(result.grasp_names),
                  result.duration_s, result.planning_time_s)  # fmt: skip
        planner.ctx.checker.set_part_pose(step.part, task.part(step.part).goal if pushed else path.poses[-1])
        motions.append(result)
    return _finish(planner, motions, started, motions[-1].arms if hold_last and motions else ())


def _finish(planner: _Planner, motions: list, started: float, holding=()) -> ArmPlan:
    """Append the return HOME (of the arms not ``holding`` a part) to the last motion; the plan."""
    away = tuple(s for s in ARMS if s not in holding and np.max(np.abs(planner.q[s] - home(s))) >= 1e-3)
    if away and motions:
        segment = _joint_segment(planner, away, {s: home(s) for s in away}, {s: planner.gap[s] for s in away})
        if isinstance(segment, Failure):
            message = f"return home: {segment.reason}"
            return ArmPlan(False, message, segment.code, tuple(motions), "", -1, time.monotonic() - started)
        last = motions[-1]
        motions[-1] = dataclasses.replace(last, segments=(*last.segments, segment))
        for side in away:
            planner.q[side] = home(side)
    final = {n: float(v) for s in ARMS for n, v in zip(arm_joint_names(s), planner.q[s])}
    elapsed = time.monotonic() - started
    message = f"{len(motions)} step motion(s), {motion_text(motions)}, planned in {elapsed:.1f} s"
    log_summary(motions)
    return ArmPlan(
        True, message, ErrorCode.SUCCESS, tuple(motions), planning_time_s=elapsed, final_positions=final
    )


def _check_inputs(steps, paths) -> None:
    if len(steps) != len(paths):
        raise RequestError(f"{len(steps)} steps but {len(paths)} part paths")
    for step, path in zip(steps, paths):
        if step.part != path.part:
            raise RequestError(f"step for part {step.part!r} paired with a path of {path.part!r}")
