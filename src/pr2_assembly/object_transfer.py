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

from pr2_assembly import reachability, se3_planning
from pr2_assembly.errors import ErrorCode
from pr2_assembly.geometry import pose_error, rotation_angle
from pr2_assembly.object_lines import Lines, StepError, assemble, path_free
from pr2_assembly.part_probe import StepProbes
from pr2_assembly.task import Task

_LOG = logging.getLogger(__name__)

CHECK_STEP_M = 0.01  # OMPL motion checks: largest motion of any part point between two checks
CARRY_ATTEMPTS = 3  # transfer plans per grasp/arm choice before the next choice
ATTEMPT_BUDGET_S = 1.0  # cap of one constrained OMPL query (the constraint may disconnect it)
TABOO_M, TABOO_COS = 0.03, math.cos(math.radians(20.0))  # the neighbourhood of a failed pose
EXTRA_ROTATION_RAD = math.radians(10.0)  # a verified path turning more is kept only if no other is


@dataclass
class StepStats:
    """Counters of one step: validity checks, OMPL time, which path was kept and for whom."""

    checks: int = 0
    ompl_s: float = 0.0
    smoothed: bool = True
    carrier: str = ""  # the grasp/arm choice whose IK the path passed ("" when not verified)
    unverified: int = 0  # planned paths that failed the exact IK check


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


class _Taboo:
    """Part poses near one where a carrier's IK failed; later attempts for the carrier avoid them."""

    def __init__(self, carry):
        self.carry = carry
        self.points = np.empty((0, 3))
        self.rotations = np.empty((0, 3, 3))

    def add(self, pose: np.ndarray) -> None:
        self.points = np.vstack([self.points, pose[None, :3, 3]])
        self.rotations = np.concatenate([self.rotations, pose[None, :3, :3]])

    def __call__(self, rotation: np.ndarray, translation: np.ndarray) -> bool:
        if not self.carry(rotation, translation):
            return False
        if len(self.points) == 0:
            return True
        near = np.sum((self.points - translation) ** 2, axis=1) < TABOO_M**2
        if not near.any():
            return True
        cos = 0.5 * (np.einsum("nij,ij->n", self.rotations[near], rotation) - 1.0)
        return not np.any(cos > TABOO_COS)


def _attempts(task, step, lines: Lines, settings: dict):
    """(carrier, filter, settings) of each constrained OMPL query, while the budget lasts."""
    began, budget = time.perf_counter(), settings["time_budget_s"]
    for carrier in _carriers(task, step, lines):
        carry = _Taboo(carrier.planning_filter(task, lines.fixed))
        for attempt in range(CARRY_ATTEMPTS):
            left = budget - (time.perf_counter() - began)
            if left <= 0.0:
                return
            tries = {**settings, "time_budget_s": min(left, ATTEMPT_BUDGET_S)}
            yield carrier, carry, {**tries, "seed": settings["seed"] + 7919 * attempt}


def carried_path(task, step, probes, lines: Lines, settings: dict, stats) -> tuple[list, list]:
    """A path one carrier follows by exact IK: each carrier, a few seeds each, within the budget.

    The first verified path is kept unless it turns the part more than needed (then the
    carrier's other attempts may find a better one). Falls back to a path planned without the
    arms (logged; ``stats.carrier`` stays empty) when nothing verifies in time.
    """
    began, best = time.perf_counter(), None
    why = "no grasp/arm choice reaches the fixed poses and follows the straight lines"
    for carrier, carry, tries in _attempts(task, step, lines, settings):
        if best is not None and best[3] != carrier.label:
            break
        try:
            poses, phases = free_path(task, step, probes, lines, tries, stats, carry)
        except StepError as exc:
            why = f"{carrier.label}: {exc}"
            continue
        check = carrier.verify(task, np.asarray(poses))
        if not check.success:
            stats.unverified += 1
            why = f"{carrier.label} fails IK at pose {check.fail_index}: {check.reason}"
            _LOG.info("%s: %s", step.part, why)
            if phases[check.fail_index] == "transfer":
                carry.add(poses[check.fail_index])
            continue
        excess = _excess_rotation(poses, step)
        best = min(best or (math.inf,), (excess, poses, phases, carrier.label), key=lambda b: b[0])
        if excess <= EXTRA_ROTATION_RAD:
            break
    if best is not None:
        stats.carrier = best[3]
        return best[1], best[2]
    _LOG.warning("%s: no arm-verified path (%s); planning without the arms", step.part, why)
    left = max(settings["time_budget_s"] - (time.perf_counter() - began), 1e-3)
    return free_path(task, step, probes, lines, {**settings, "time_budget_s": left}, stats)
