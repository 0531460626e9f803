"""A replan's object and arm plans of some steps: the budgets a recovery may grow.

A recovery plans several steps in the budget a first plan's step gets, on a machine that may be
loaded, so a planning call that ran out of its budget is tried once with a larger one, as long
as the run's time limit leaves room for it (the limit bounds the whole recovery).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning import CALL_BUDGET_S
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.pipeline import stations

# A replan's object planning that ran out of its budget (a recovery plans several steps in the
# budget a first plan's step gets, and the machine may be loaded) is tried once with this many
# times the budget; the run's time limit still bounds the recovery
BUDGET_GROWTH = 2.0
# The same for a replan's arm planning call that ran out of its budget before a step (kit_chair
# seed 2 drop@1: frame_right, frame_left through a set-down and on to its goal took the 60 s,
# 67-74 s of CPU, and 120 s of a loaded machine; the seat's step never started), with this growth
ARM_BUDGET_SIGN = "the call's time budget"
ARM_BUDGET_GROWTH = 3.0


def time_left_s(run) -> float:
    """The run's time limit less its planning and simulation so far (s; the limit as
    :func:`.recovery._bounds_spent` reads it)."""
    settings = run.settings
    limit = settings.run_time_limit_s if settings.time_limit_s is None else settings.time_limit_s
    return float(limit) - sum(getattr(run.report, "timings_s", {}).values())


def _room(run, budget: float, grown: float) -> bool:
    """True if a call just made with ``budget`` may be made again with ``grown``: it is the
    first try (not ``grown`` already) and the run's time limit leaves that much."""
    if budget == grown:
        return False
    left = time_left_s(run)
    if left < grown:
        run.progress(
            f"not planning again with a larger budget: {max(left, 0.0):.0f} s of the run's time left"
        )
    return left >= grown


def plan_motions(run, current, steps, seed: int, poses: dict):
    """Object and arm plans of ``steps`` from ``current`` (its parts at ``poses``):
    (paths, arms, ''), or (failed plan, None, why not). A part pushed home is planned to its
    release, as in the first plan (:func:`.stations.released_steps`)."""
    backend, settings = run.backend, run.settings
    steps = stations.released_steps(current, steps)
    for budget in (settings.object_time_budget_s, BUDGET_GROWTH * settings.object_time_budget_s):
        paths = run.timed(
            "object",
            lambda budget=budget: backend.plan_object_paths(
                current, steps, settings.planner, seed, budget, turn_threads=settings.turn_threads
            ),
        )
        grown = BUDGET_GROWTH * settings.object_time_budget_s
        if paths.success or paths.error_code != ErrorCode.TIMEOUT or not _room(run, budget, grown):
            break
        run.progress(f"{paths.message}; planning again with {BUDGET_GROWTH:g} times the time budget")
    if not paths.success:
        return paths, None, unreachable(paths, poses, "no part path")
    vel, acc = settings.velocity_scaling, settings.acceleration_scaling
    for budget in (0.0, ARM_BUDGET_GROWTH * CALL_BUDGET_S):  # 0: the planner's own call budget
        arms = run.timed(
            "arm",
            lambda budget=budget: backend.plan_arm_motion(
                current, steps, paths.paths, seed, vel, acc, start_q=dict(run.arm_q), call_budget_s=budget
            ),
        )
        grown = ARM_BUDGET_GROWTH * CALL_BUDGET_S
        if arms.success or arms.error_code != ErrorCode.TIMEOUT or ARM_BUDGET_SIGN not in arms.message:
            break
        if not _room(run, budget, grown):
            break
        run.progress(
            f"{arms.message}; planning the arms again with {ARM_BUDGET_GROWTH:g} times the call budget"
        )
    if not arms.success:
        return arms, None, unreachable(arms, poses, "no arm motion")
    return paths, arms, ""


def unreachable(plan, poses: dict, what: str) -> str:
    part = plan.failed_part
    if not part:
        return f"{what}: {plan.message}"
    where = np.round(poses[part][:3, 3], 3).tolist()
    return f"{part} cannot be reached where it lies at {where} m ({what}: {plan.message})"
