"""A replan's object and arm plans of some steps: the budgets a recovery may grow.

A recovery plans several steps in the budget a first plan's step gets, on a machine that may be
loaded, so a planning call that ran out of its budget (``ErrorCode.TIMEOUT``) is tried once with
a larger one. The run's time limit is wall time, so it cuts no budget and decides no retry (either
would plan differently on a slower machine): each call runs under a wall cap of the run's time
left, and once the limit is spent the run ends with the cap's TIMEOUT (:func:`spent` raises
:class:`~pr2_assembly.model.work_clock.WallCapError`; no other seed is tried).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning import CALL_BUDGET_S
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.pipeline import stations

# A replan's object planning that ran out of its budget (a recovery plans several steps in the
# budget a first plan's step gets, and the machine may be loaded) is tried once with this many
# times the budget; the run's time limit still bounds the recovery
BUDGET_GROWTH = 2.0
# The same for a replan's arm planning call that ran out of its budget before a step (kit_chair
# seed 2 drop@1: frame_right, frame_left through a set-down and on to its goal took the 60 s,
# 67-74 s of CPU, and 120 s of a loaded machine; the seat's step never started), with this growth
ARM_BUDGET_GROWTH = 3.0


def limit_s(settings) -> float:
    """The run's time limit (s): ``--time-limit``, else ``run_time_limit_s`` (as
    :func:`.recovery._bounds_spent` reads it)."""
    return float(settings.run_time_limit_s if settings.time_limit_s is None else settings.time_limit_s)


def time_left_s(run) -> float:
    """The run's time limit (:func:`limit_s`) less its planning and simulation so far (s)."""
    return limit_s(run.settings) - sum(getattr(run.report, "timings_s", {}).values())


def capped(run, budget: float) -> float:
    """``budget`` (work seconds), uncut: each call runs under a wall cap of the run's time left
    (:func:`limited`). Raises WallCapError once the run's time limit is spent (:func:`spent`)."""
    spent(run)
    return float(budget)


def limited(run):
    """The wall cap of a replan's call: the run's time left (:func:`time_left_s`)."""
    return work_clock.wall_cap(
        max(time_left_s(run), 0.0), f"the run's time limit of {limit_s(run.settings):.0f} s"
    )


def _room(budget: float, grown: float) -> bool:
    """True if a call just made with ``budget`` may be made again with ``grown``: it is the first
    try. Never wall time: the grown call runs under its wall cap (:func:`limited`)."""
    return budget != grown


def spent(run) -> str:
    """'' while the run's time limit leaves wall time; once it is spent, raises WallCapError (the
    run ends with the cap's TIMEOUT: going on differently or with another seed would make the
    plan depend on the machine's speed). A planning step without a budget of its own (a slide's
    push motion) asks before it starts."""
    if time_left_s(run) > 0.0:
        return ""
    limit = limit_s(run.settings)
    raise work_clock.WallCapError(
        f"{work_clock.WALL_CAP_NOTE}: the run's time limit of {limit:.1f} s is spent"
    )


def plan_motions(run, current, steps, seed: int, poses: dict):
    """Object and arm plans of ``steps`` from ``current`` (its parts at ``poses``):
    (paths, arms, ''), or (failed plan, None, why not). A part pushed home is planned to its
    release, as in the first plan (:func:`.stations.released_steps`). Each call runs under a
    wall cap of the run's time left (:func:`limited`)."""
    steps = stations.released_steps(current, steps)
    paths = _object_paths(run, current, steps, seed)
    if not paths.success:
        return paths, None, unreachable(paths, poses, "no part path")
    arms = _arm_motions(run, current, steps, seed, paths)
    if not arms.success:
        return arms, None, unreachable(arms, poses, "no arm motion")
    return paths, arms, ""


def _object_paths(run, current, steps, seed: int):
    """The object plan of ``steps``; a call out of its budget (``ErrorCode.TIMEOUT``) is made
    once more with :data:`BUDGET_GROWTH` times it (both under the run's wall cap)."""
    backend, settings = run.backend, run.settings
    grown = BUDGET_GROWTH * settings.object_time_budget_s
    for budget in (settings.object_time_budget_s, grown):
        cut = capped(run, budget)
        with limited(run):
            paths = run.timed(
                "object",
                lambda cut=cut: backend.plan_object_paths(
                    current, steps, settings.planner, seed, cut, turn_threads=settings.turn_threads
                ),
            )
        if paths.success or paths.error_code != ErrorCode.TIMEOUT or not _room(budget, grown):
            break
        run.progress(f"{paths.message}; planning again with {BUDGET_GROWTH:g} times the time budget")
    return paths


def _arm_motions(run, current, steps, seed: int, paths):
    """The arm plan of ``steps`` along ``paths``; a call out of its budget
    (``ErrorCode.TIMEOUT``, whatever its message says) is made once more with
    :data:`ARM_BUDGET_GROWTH` times the planner's call budget (both under the run's wall
    cap). The first call budget is the backend's own (0)."""
    backend, settings = run.backend, run.settings
    own = float(getattr(backend, "arm_call_budget_s", CALL_BUDGET_S))
    grown = ARM_BUDGET_GROWTH * own
    vel, acc = settings.velocity_scaling, settings.acceleration_scaling
    for budget in (own, grown):
        cut = capped(run, budget)
        asked = 0.0 if cut == own else cut  # 0: the planner's own call budget
        with limited(run):
            arms = run.timed(
                "arm",
                lambda asked=asked: backend.plan_arm_motion(
                    current, steps, paths.paths, seed, vel, acc, start_q=dict(run.arm_q), call_budget_s=asked
                ),
            )
        if arms.success or arms.error_code != ErrorCode.TIMEOUT or not _room(budget, grown):
            break
        run.progress(
            f"{arms.message}; planning the arms again with {ARM_BUDGET_GROWTH:g} times the call budget"
        )
    return arms


def unreachable(plan, poses: dict, what: str) -> str:
    part = plan.failed_part
    if not part:
        return f"{what}: {plan.message}"
    where = np.round(poses[part][:3, 3], 3).tolist()
    return f"{part} cannot be reached where it lies at {where} m ({what}: {plan.message})"
