"""The transfer of one step: an OMPL query between the fixed lines, optionally for the robot.

:func:`free_path` plans the transfer (collision-free with the clearance margin) and assembles
the whole path. :func:`carried_path` plans it for the robot, for each grasp/arm choice (a
:class:`reachability.Carrier`) that holds the part at the fixed poses and follows both straight
lines by IK, in the arm planner's order:

1. the SE(3) transfer's validity callback also asks the choice's
   :class:`reachability.CarryFilter` (the arm's wrist stays inside its reach, with a margin when
   the fixed poses allow one: a table lookup, ~3 us);
2. the finished path must pass what the arm planner will run: IK along the whole path from the
   arm planner's first solutions without branch jumps (:func:`ik_follow.follow_path`), then arm
   collisions, approach and retreat (:class:`carry_check.ArmScene`);
3. from a choice's second attempt on (a fresh SE(3) query costs a fraction of a repair and
   often passes), a one-arm path whose IK breaks off (or whose final branch cannot retreat) is
   repaired with a joint-space bridge (:func:`joint_transfer.repair`) and checked again;
4. else the next seed, then the next choice, within the step's share of the time budget.

Every budget here is work seconds (:mod:`pr2_assembly.model.work_clock`): which attempt, repair
or choice comes next depends on counted checks, never on the machine's speed.

A squeeze carrier's filter also keeps the part at orientations its squeeze holds it in
(:class:`~pr2_assembly.arm_planning.SqueezeCarry`: the weight's lever about the squeeze axis
within the pads' torsion), and the finished path is checked pose by pose; the fallback planned
without the arms keeps the first squeeze that holds at the fixed poses.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model import Task, work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.object_planning import joint_transfer, reachability, se3_planning
from pr2_assembly.object_planning.object_lines import Lines, StepError, assemble, path_free
from pr2_assembly.object_planning.part_probe import StepProbes
from pr2_assembly.object_planning.scale import CHECK_STEP_M

_LOG = logging.getLogger(__name__)

SE3_ATTEMPTS = 3  # SE(3) transfers (each repaired if needed) per grasp/arm choice
ATTEMPT_BUDGET_S = 1.0  # cap of one constrained OMPL query (the constraint may disconnect it)
SQUEEZE_ATTEMPT_S = 3.0  # a squeeze's: the orientations it holds at take longer to connect
MIN_ATTEMPT_S = 0.15  # no attempt or repair starts with less time than this (smoothing alone ~0.1 s)
FALLBACK_S = 0.4  # the search leaves this much of the step's budget to the plain transfer
MARGIN_SHARE = 0.05  # a search with a fallback margin relaxes to it after this share of its time
SMOOTH_SHARE = 0.1  # a free-flying transfer's smoothing may take this share of its budget ...
RECHECK_SHARE = 0.03  # ... and its re-check, densification and clearance the last share,
RECHECK_MIN_S = 0.1  # at least this long (an exact re-check of a long path: ~0.1 s)
RESOLVED_PATHS = 3  # unverified one-arm paths (the first, in seed order) tried with the free joint resolved


@dataclass
class StepStats:
    """Counters of one step: validity checks, OMPL time, which path was kept and for whom."""

    checks: int = 0
    ompl_s: float = 0.0
    smoothed: bool = True
    carrier: str = ""  # the grasp/arm choice whose IK the path passed ("" when not verified)
    unverified: int = 0  # planned paths that failed the exact IK check
    kind: str = ""  # how the kept transfer was planned: "se3", or "repaired" in joint space
    search_s: float = 0.0  # OMPL solve time
    smooth_s: float = 0.0  # smoothing time
    clearance: float = float("nan")  # margin (task units) the kept path was planned with
    relaxed: bool = False  # the search went on with the fallback margin


def _transfer(
    probes: StepProbes, task: Task, lines: Lines, settings: dict, stats: StepStats, carry=None, fallback=None
) -> se3_planning.TransferResult:
    fraction = se3_planning.resolution_fraction(*task.workspace, probes.lengths.check_step, probes.radius)
    free = probes.margin.free_rt
    valid = free if carry is None else (lambda rotation, t: carry(rotation, t) and free(rotation, t))
    if fallback is not None:  # the margin's search goes on with the fallback's after its share

        def looser(rotation, t) -> bool:
            return fallback().margin.free_rt(rotation, t)

        settings = {**settings, "relaxed": (looser, MARGIN_SHARE * settings["time_budget_s"])}
    result = se3_planning.plan_transfer(
        valid,
        lines.lift_off,
        lines.pre_insert,
        task.workspace,
        fraction=fraction,
        radius_m=probes.radius,
        rope=(probes.lengths.rope_step, probes.lengths.rope_tolerance),
        thorough=task.robot is not None,
        **settings,
    )
    stats.checks += result.checks
    stats.ompl_s += result.ompl_s
    stats.search_s += result.solve_s
    stats.smooth_s += result.simplify_s
    if not result.solved:  # budget spent (RRT-style planners report an approximate path then)
        timeout = result.status in ("Timeout", "Approximate solution")
        budget, planner = settings["time_budget_s"], settings["planner"]
        reason = f"no path from lift-off to pre-insertion within {budget:.2f} s ({planner}: {result.status})"
        raise StepError(ErrorCode.TIMEOUT if timeout else ErrorCode.NO_PATH, reason)
    return result


def _budget_shares(task, settings: dict) -> dict:
    """A free-flying transfer's settings: the search, then the smoothing, end within the budget.

    The search gets what the smoothing and re-check shares leave; the smoothing at most
    :data:`SMOOTH_SHARE` of the budget and never past the re-check's share. A path the PR2 must
    carry keeps its full search and thorough smoothing (its attempts bound themselves).
    """
    if task.robot is not None:
        return settings
    budget = settings["time_budget_s"]
    recheck = min(max(RECHECK_SHARE * budget, RECHECK_MIN_S), 0.5 * budget)
    search = max(budget * (1.0 - SMOOTH_SHARE) - recheck, 1e-3)
    deadline = work_clock.deadline(budget - recheck)
    return {**settings, "time_budget_s": search, "deadline": deadline, "smooth_s": SMOOTH_SHARE * budget}


def free_path(task, step, probes, lines: Lines, settings: dict, stats, carry=None) -> tuple[list, list]:
    """Depart + OMPL transfer (smoothed, else raw) + insert, re-checked; raises StepError.

    ``settings["fallback"]`` (optional): a function returning StepProbes with a smaller margin
    (built on first use, the same object every call). Where the search with the margin finds
    nothing in :data:`MARGIN_SHARE` of the time, it goes on with the smaller one
    (``stats.relaxed``), and the path is re-checked with those probes.
    """
    settings = dict(settings)
    fallback = settings.pop("fallback", None)
    result = _transfer(probes, task, lines, _budget_shares(task, settings), stats, carry, fallback)
    stats.relaxed = result.relaxed
    probes = fallback() if result.relaxed else probes
    for transfer, smoothed in ((result.smoothed, True), (result.raw, False)):
        poses, phases = assemble(lines, transfer)
        if path_free(probes, poses, phases, planned=True):
            stats.smoothed = smoothed
            return poses, phases
        _LOG.warning("%s: %s path failed the re-check", step.part, "smoothed" if smoothed else "raw")
    raise StepError(ErrorCode.NO_PATH, "the planned path failed the final collision re-check")


def _carriers(task, step, lines: Lines):
    """Grasp/arm choices that reach the fixed poses and follow both straight lines by IK.

    A generator: the lines are followed for a choice only when the search gets to it.
    """
    moves = [np.asarray(lines.depart()), np.asarray(lines.insert())]
    for carrier in reachability.carriers(task, step.part, lines.fixed):
        if all(carrier.verify(task, move).success for move in moves):
            yield carrier


def _repaired(task, step, probes, path: tuple, carrier, settings: dict) -> tuple[list, list]:
    """The path with a joint-space bridge where the carrier's arm cannot follow it; raises StepError."""
    (side, grasp), part, arms = next(iter(carrier.grasps.items())), task.part(step.part), probes.scene.arms()
    ends = arms.retreat_starts(step.part, step.target, side, grasp)
    part_free = probes.margin.free

    def free(_q: np.ndarray, pose: np.ndarray) -> bool:  # the arm is checked with the whole path
        return part_free(pose)

    found = joint_transfer.repair(
        task, part, *path, side, grasp, free,
        (settings["time_budget_s"], settings["seed"], CHECK_STEP_M), (arms.q[side], ends or None),
    )  # fmt: skip
    if found is None:
        raise StepError(ErrorCode.NO_PATH, f"no joint-space bridge in {settings['time_budget_s']:.2f} s")
    if not path_free(probes, *found):
        raise StepError(ErrorCode.NO_PATH, "the joint-space bridge failed the collision re-check")
    return found


def _attempts(task, step, lines: Lines, settings: dict, budget: float):
    """(carrier, filter, settings) of each SE(3) attempt, while the search ``budget`` (s) lasts.

    ``settings["deadline"]`` is when the search ends (work clock units).
    """
    deadline = work_clock.deadline(budget)
    for carrier in _carriers(task, step, lines):
        carry = carrier.planning_filter(task, lines.fixed)
        for attempt in range(SE3_ATTEMPTS):
            left = work_clock.left_s(deadline)
            if left <= MIN_ATTEMPT_S:
                return
            cap = ATTEMPT_BUDGET_S if carrier.squeeze is None else SQUEEZE_ATTEMPT_S
            tries = {**settings, "time_budget_s": min(left, cap), "deadline": deadline}
            yield carrier, carry, {**tries, "seed": settings["seed"] + 7919 * attempt, "repair": attempt > 0}


def _verify(task, step, probes, carrier, poses: list) -> tuple[object, bool]:
    """Exact IK along the path for the carrier, then its arm collisions, approach and retreat.

    Like the arm planner, a one-arm carry takes the first start whose track IK follows and whose
    carry is collision-free. Returns the check and whether it got past the IK (a failure after
    it is the arm's).
    """
    arms, poses = probes.scene.arms(), np.asarray(poses)
    arms.sync(probes.poses)
    accept, collided = None, []
    if len(carrier.grasps) == 1:

        def accept(side: str, track: np.ndarray):
            collided.append(arms.collisions(step.part, poses, carrier.grasps, {side: track}))
            return collided[-1]

    check = carrier.verify(task, poses, arms.q, accept=accept)  # windowed IK: fast, a little strict
    if not check.success:
        return check, bool(collided)
    if collided and collided[-1].success:  # the accepted track's carry is collision-free
        return arms.escapes(step.part, poses, carrier.grasps, check.q), True
    return arms.check(step.part, poses, carrier.grasps, check.q), True


def _keeps_squeeze(carrier, poses: list) -> None:
    """Raise StepError unless a squeeze carrier's squeeze holds the part at every pose: the
    search checks the transfer's states, this the whole path between them (straight lines too)."""
    slip = None if carrier.squeeze is None else carrier.squeeze.first_slip(np.asarray(poses))
    if slip is not None:
        raise StepError(ErrorCode.NO_PATH, f"the squeeze lets go at pose {slip} of {len(poses)} (tilted)")


def _attempt(task, step, probes, lines, carrier, carry, tries: dict, stats):
    """One attempt: an SE(3) path, repaired in joint space (one arm) if the IK cannot follow it.

    Returns ``(poses, phases, kind, check)``; raises StepError.
    """
    deadline, may_repair = tries.pop("deadline"), tries.pop("repair")
    poses, phases = free_path(task, step, probes, lines, tries, stats, carry)
    _keeps_squeeze(carrier, poses)
    check, followed = _verify(task, step, probes, carrier, poses)
    mendable = not followed or check.reason.startswith("retreat")  # IK or the final branch
    if check.success or not mendable or not may_repair or len(carrier.grasps) > 1:
        return poses, phases, "se3", check
    stats.unverified += 1
    _LOG.info(
        "%s: %s fails IK at pose %d (%s); repairing", step.part, carrier.label, check.fail_index, check.reason
    )
    left = min(work_clock.left_s(deadline), ATTEMPT_BUDGET_S)
    if left <= MIN_ATTEMPT_S:
        raise StepError(ErrorCode.TIMEOUT, "no time left to repair the path")
    poses, phases = _repaired(task, step, probes, (poses, phases), carrier, {**tries, "time_budget_s": left})
    _keeps_squeeze(carrier, poses)
    return poses, phases, "repaired", _verify(task, step, probes, carrier, poses)[0]


@dataclass
class _Kept:
    """A verified path: poses, phases, carrier label, kind, the arms' configurations after it."""

    poses: list
    phases: list
    carrier: str
    kind: str
    ends: dict


def _search(task, step, probes, lines: Lines, settings: dict, stats, budget: float, reserve: float):
    """The first verified path (a :class:`_Kept`) or None, and the last failure's text.

    The SE(3) attempts take the search ``budget`` (s); the resolved carries of the paths that
    failed end by ``reserve`` (work clock), where the fallback's time begins."""
    why = "no grasp/arm choice reaches the fixed poses and follows the straight lines"
    unverified = []
    for carrier, carry, tries in _attempts(task, step, lines, settings, budget):
        try:
            poses, phases, kind, check = _attempt(task, step, probes, lines, carrier, carry, tries, stats)
        except StepError as exc:
            why = f"{carrier.label}: {exc}"
            continue
        if check.success:
            return _Kept(poses, phases, carrier.label, kind, probes.scene.arms().ends), ""
        stats.unverified += 1
        why = f"{carrier.label} ({kind}) fails at pose {check.fail_index}: {check.reason}"
        _LOG.info("%s: %s", step.part, why)
        if len(carrier.grasps) == 1 and carrier.squeeze is None and len(unverified) < RESOLVED_PATHS:
            unverified.append((carrier, poses, phases, kind))  # the attempts' order: set by the seed
    return _resolved(step, probes, unverified, reserve), why


def _resolved(step, probes, unverified: list, deadline: float):
    """The first of the ``unverified`` paths (carrier, poses, phases, kind: the search's first
    one-arm failures in their order, which the seed sets) whose one-arm carry
    the arm planner resolves (its free joint chosen along the path, which it asks for when no
    choice works by the nearest IK), as a :class:`_Kept`; None if none or when ``deadline``
    (work clock) passes. A path that verified by the nearest IK is kept as before."""
    arms = probes.scene.arms()
    for carrier, poses, phases, kind in unverified:
        if work_clock.passed(deadline):
            return None
        arms.sync(probes.poses)
        ((side, grasp),) = carrier.grasps.items()
        if arms.resolved(step.part, np.asarray(poses), side, grasp, deadline).success:
            return _Kept(poses, phases, carrier.label, f"{kind}, resolved", arms.ends)
    return None


def carried_path(
    task, step, probes, lines: Lines, settings: dict, stats, search_s: float
) -> tuple[list, list]:
    """The first path a grasp/arm choice passes the arm planner's checks with (see the module).

    The search takes at most ``search_s`` work seconds; when nothing verifies by then, the step falls
    back to a path planned without the arms (logged; ``stats.carrier`` stays empty) within the
    rest of ``settings["time_budget_s"]``. The arms' state (as the arm planner will leave them)
    moves on (HOME after a fallback: the arm planner's choice is unknown then).
    """
    began = work_clock.units()
    reserve = work_clock.deadline(settings["time_budget_s"] - FALLBACK_S)  # the fallback's from here
    search_s = min(search_s, work_clock.left_s(reserve))
    best, why = _search(task, step, probes, lines, settings, stats, search_s, reserve)
    probes.scene.arms().commit(best.ends if best else {})
    if best is not None:
        stats.carrier, stats.kind = best.carrier, best.kind
        return best.poses, best.phases
    _LOG.warning("%s: no path the arms can carry (%s); planning without the arms", step.part, why)
    left = max(settings["time_budget_s"] - work_clock.spent_s(began), MIN_ATTEMPT_S)
    squeeze = reachability.squeeze_filter(task, step.part, lines.fixed)  # None but for a squeeze
    return free_path(task, step, probes, lines, {**settings, "time_budget_s": left}, stats, squeeze)
