"""The transfer of one step: an OMPL query between the fixed lines, optionally for the robot.

:func:`free_path` plans the transfer (collision-free with the clearance margin) and assembles
the whole path. :func:`carried_path` plans it for the robot: for each grasp/arm choice that holds
the part at the fixed poses and follows both straight lines by IK, in the arm planner's order,
the validity callback also asks the choice's :class:`reachability.CarryFilter` (the arm's wrist
stays inside its reach, with a margin when the fixed poses allow one), and the finished path must
pass :func:`reachability.follow_path` (exact IK along the whole path, as the arm planner will
run it); else it is replanned with other seeds, then with the next choice.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from pr2_assembly import joint_transfer, reachability, se3_planning
from pr2_assembly.errors import ErrorCode
from pr2_assembly.geometry import pose_error, rotation_angle
from pr2_assembly.object_lines import Lines, StepError, assemble, path_free
from pr2_assembly.part_probe import StepProbes
from pr2_assembly.task import Task

_LOG = logging.getLogger(__name__)

CHECK_STEP_M = 0.01  # OMPL motion checks: largest motion of any part point between two checks
SE3_ATTEMPTS = 3  # SE(3) transfers (each repaired if needed) per grasp/arm choice
ATTEMPT_BUDGET_S = 1.0  # cap of one constrained OMPL query (the constraint may disconnect it)
EXTRA_ROTATION_RAD = math.radians(10.0)  # a verified path turning more than needed ...
QUALITY_TRIES = 0  # ... makes way for this many more attempts, and the one turning least is kept


@dataclass
class StepStats:
    """Counters of one step: validity checks, OMPL time, which path was kept and for whom."""

    checks: int = 0
    ompl_s: float = 0.0
    smoothed: bool = True
    carrier: str = ""  # the grasp/arm choice whose IK the path passed ("" when not verified)
    unverified: int = 0  # planned paths that failed the exact IK check
    kind: str = ""  # how the kept transfer was planned: "se3", or "repaired" in joint space


def _transfer(
    probes: StepProbes, task: Task, lines: Lines, settings: dict, stats: StepStats, carry=None
) -> se3_planning.TransferResult:
    fraction = se3_planning.resolution_fraction(*task.workspace, CHECK_STEP_M, probes.radius)
    free = probes.margin.free_rt
    valid = free if carry is None else (lambda rotation, t: carry(rotation, t) and free(rotation, t))
    result = se3_planning.plan_transfer(
        valid,
        lines.lift_off,
        lines.pre_insert,
        task.workspace,
        fraction=fraction,
        radius_m=probes.radius,
        **settings,
    )
    stats.checks += result.checks
    stats.ompl_s += result.ompl_s
    if not result.solved:  # budget spent (RRT-style planners report an approximate path then)
        timeout = result.status in ("Timeout", "Approximate solution")
        budget, planner = settings["time_budget_s"], settings["planner"]
        reason = f"no path from lift-off to pre-insertion within {budget:.2f} s ({planner}: {result.status})"
        raise StepError(ErrorCode.TIMEOUT if timeout else ErrorCode.NO_PATH, reason)
    return result


def free_path(task, step, probes, lines: Lines, settings: dict, stats, carry=None) -> tuple[list, list]:
    """Depart + OMPL transfer (smoothed, else raw) + insert, re-checked; raises StepError."""
    result = _transfer(probes, task, lines, settings, stats, carry)
    for transfer, smoothed in ((result.smoothed, True), (result.raw, False)):
        poses, phases = assemble(lines, transfer)
        if path_free(probes, poses, phases):
            stats.smoothed = smoothed
            return poses, phases
        _LOG.warning("%s: %s path failed the re-check", step.part, "smoothed" if smoothed else "raw")
    raise StepError(ErrorCode.NO_PATH, "the planned path failed the final collision re-check")


def _carriers(task, step, lines: Lines) -> list:
    """Grasp/arm choices that reach the fixed poses and follow both straight lines by IK."""
    found = reachability.carriers(task, step.part, lines.fixed)
    moves = [np.asarray(lines.depart()), np.asarray(lines.insert())]
    return [c for c in found if all(c.verify(task, move).success for move in moves)]


def _excess_rotation(poses: list, step) -> float:
    """Rotation (rad) of the path beyond the straight-line rotation from start to target."""
    turned = sum(rotation_angle(a[:3, :3], b[:3, :3]) for a, b in itertools.pairwise(poses))
    return turned - pose_error(step.start, step.target)[1]


def _repaired(task, step, probes, path: tuple, carrier, settings: dict) -> tuple[list, list]:
    """The path with a joint-space bridge where the carrier's arm cannot follow it; raises StepError."""
    (side, grasp), part = next(iter(carrier.grasps.items())), task.part(step.part)
    found = joint_transfer.repair(
        task, part, *path, side, grasp, probes.margin.free_rt,
        (settings["time_budget_s"], settings["seed"], CHECK_STEP_M),
    )  # fmt: skip
    if found is None:
        raise StepError(ErrorCode.NO_PATH, f"no joint-space bridge in {settings['time_budget_s']:.2f} s")
    if not path_free(probes, *found):
        raise StepError(ErrorCode.NO_PATH, "the joint-space bridge failed the collision re-check")
    return found


def _attempts(task, step, lines: Lines, settings: dict):
    """(carrier, filter, settings) of each SE(3) attempt, while the budget lasts."""
    began, budget = time.perf_counter(), settings["time_budget_s"]
    for carrier in _carriers(task, step, lines):
        carry = carrier.planning_filter(task, lines.fixed)
        for attempt in range(SE3_ATTEMPTS):
            left = budget - (time.perf_counter() - began)
            if left <= 0.0:
                return
            tries = {**settings, "time_budget_s": min(left, ATTEMPT_BUDGET_S)}
            yield carrier, carry, {**tries, "seed": settings["seed"] + 7919 * attempt}


def _verify(task, step, probes, carrier, poses: list) -> tuple[object, bool]:
    """Exact IK along the path for the carrier, then its arm collisions, approach and retreat.

    Returns the check and whether it got past the IK (a failure after it is the arm's).
    """
    check = carrier.verify(task, np.asarray(poses))
    if not check.success or probes.scene is None:
        return check, check.success
    arms = probes.scene.arms()
    arms.sync(probes.poses)
    return arms.check(step.part, np.asarray(poses), carrier.grasps, check.q), True


def _attempt(task, step, probes, lines, carrier, carry, tries: dict, stats):
    """One attempt: an SE(3) path, repaired in joint space (one arm) if the IK cannot follow it.

    Returns ``(poses, phases, kind, check)``; raises StepError.
    """
    poses, phases = free_path(task, step, probes, lines, tries, stats, carry)
    check, followed = _verify(task, step, probes, carrier, poses)
    if check.success or followed or len(carrier.grasps) > 1:  # a bridge only mends the IK
        return poses, phases, "se3", check
    stats.unverified += 1
    _LOG.info(
        "%s: %s fails IK at pose %d (%s); repairing", step.part, carrier.label, check.fail_index, check.reason
    )
    poses, phases = _repaired(task, step, probes, (poses, phases), carrier, tries)
    return poses, phases, "repaired", _verify(task, step, probes, carrier, poses)[0]


def carried_path(task, step, probes, lines: Lines, settings: dict, stats) -> tuple[list, list]:
    """A path one carrier follows by exact IK: each carrier's attempts, within the budget.

    The first verified path is kept unless it turns the part more than needed (then the
    carrier's next attempt may find a better one). Falls back to a path planned without the
    arms (logged; ``stats.carrier`` stays empty) when nothing verifies in time.
    """
    began, best, verified = time.perf_counter(), None, 0
    why = "no grasp/arm choice reaches the fixed poses and follows the straight lines"
    for carrier, carry, tries in _attempts(task, step, lines, settings):
        if best is not None and (best[3] != carrier.label or verified > QUALITY_TRIES):
            break
        try:
            poses, phases, kind, check = _attempt(task, step, probes, lines, carrier, carry, tries, stats)
        except StepError as exc:
            why = f"{carrier.label}: {exc}"
            continue
        if not check.success:
            stats.unverified += 1
            why = f"{carrier.label} ({kind}) fails IK at pose {check.fail_index}: {check.reason}"
            _LOG.info("%s: %s", step.part, why)
            continue
        excess, verified = _excess_rotation(poses, step), verified + 1
        best = min(best or (math.inf,), (excess, poses, phases, carrier.label, kind), key=lambda b: b[0])
        if excess <= EXTRA_ROTATION_RAD:
            break
    if best is not None:
        stats.carrier, stats.kind = best[3], best[4]
        return best[1], best[2]
    _LOG.warning("%s: no arm-verified path (%s); planning without the arms", step.part, why)
    left = max(settings["time_budget_s"] - (time.perf_counter() - began), 1e-3)
    return free_path(task, step, probes, lines, {**settings, "time_budget_s": left}, stats)
