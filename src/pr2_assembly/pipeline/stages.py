"""The orchestration: the planning stages plus execution, through a :class:`~.backend.Backend`.

:func:`assemble` runs the stages with retries (another seed means other paths and other
grasp/arm choices downstream), executes step by step, and returns an
:class:`~.report.AssemblyReport`. The backends are in :mod:`.backend` (in process) and
``pr2_assembly.ros.ros_backend`` (the ROS graph); the report types in :mod:`.report`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from pr2_assembly.model import Task
from pr2_assembly.model.busy_cores import Stopwatch
from pr2_assembly.model.errors import ErrorCode, NodeLostError, RequestError
from pr2_assembly.model.work_clock import WALL_CAP_NOTE, WallCapError, is_wall_cap, wall_cap
from pr2_assembly.pipeline import recovery, stations
from pr2_assembly.pipeline.backend import Backend
from pr2_assembly.pipeline.report import AssemblyReport, StepReport

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Settings:
    """Pipeline options. ``stop_after`` is one of ``task``, ``object``, ``arm`` or None (run all)."""

    seed: int = 0
    planner: str = "RRTConnect"
    method: str = "verified"
    task_time_budget_s: float = 10.0  # the task planner's whole search (FurnitureBench: 2 to 10 s)
    object_time_budget_s: float = 8.0  # whole call; the bookshelf needs up to ~6 s on 2 busy cores
    base_time_budget_s: float = 5.0  # OMPL time per base drive
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0
    attempts: int = 3
    time_limit_s: float | None = None  # wall time the run's attempts share (a wall cap: no budget shrinks)
    stop_after: str | None = None
    simulate: bool = True
    position_tolerance_m: float = 0.01
    orientation_tolerance_rad: float = float(np.radians(3.0))
    max_recoveries: int = 3  # replans from the simulated state per run (pipeline.recovery)
    run_time_limit_s: float = 900.0  # no recovery starts after this much planning and simulation
    faults: tuple = ()  # simulation.Fault s injected on purpose (tests, bench recover)
    turn_threads: bool = False  # a screwed part turns at its pitch over its last cm (object planning)

    def __post_init__(self):
        if self.max_recoveries < 0:
            raise RequestError(f"max_recoveries: expected 0 or more, got {self.max_recoveries}")
        for name in ("position_tolerance_m", "orientation_tolerance_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):  # checked before anything runs
                raise RequestError(f"{name}: expected a positive tolerance, got {value}")


def _timed(report: AssemblyReport, stage: str, call: Callable):
    clock = Stopwatch.start()  # CPU (children's too: CoACD's): what busy cores do not inflate
    try:
        return call()
    finally:
        wall_s, cpu_s = clock.elapsed()
        report.timings_s[stage] += wall_s
        report.cpu_s[stage] += cpu_s


def _fail(report: AssemblyReport, message: str, code) -> AssemblyReport:
    report.success, report.message, report.error_code = False, message, int(code)
    return report


def _plan_motion(backend, report: AssemblyReport, settings: Settings, steps, seed: int, progress) -> bool:
    """Base, object then arm planning with one seed (another seed: other paths, grasps and arms);
    the object and arm planners run once per station (:mod:`.stations`)."""
    timed = lambda stage, call: _timed(report, stage, call)  # noqa: E731
    return stations.plan_motion(backend, report, settings, steps, seed, progress, timed)


def _record_plan(report: AssemblyReport) -> None:
    """Mark the steps planned, with the arms of their motion (paired by index: a part can move twice).

    Stopped after object planning, a step is planned when its part has a path.
    """
    motions = list(report.arm_plan.motions) if report.arm_plan else []
    last = report.arm_plan if report.arm_plan is not None else report.object_plan
    for k, step_report in enumerate(report.steps):
        step_report.planned = last is not None and last.success
        step_report.arm = "+".join(motions[k].arms) if k < len(motions) else ""


def _execute(backend, report: AssemblyReport, settings: Settings, steps, seed: int, hooks) -> None:
    """Execute the steps in order, driving the base to a step's station first when it has a new
    one, monitored after every segment and recovered from what went wrong (:mod:`.recovery`);
    stop at the first step that fails otherwise (the arms are then off the plan). ``hooks``:
    (progress, on_step, fault injector or None)."""
    timed = lambda stage, call: _timed(report, stage, call)  # noqa: E731
    progress, on_step, injector = hooks
    recovery.execute(recovery.Run(backend, report, settings, progress, on_step, timed, injector, seed), steps)


def _injector(settings: Settings):
    """The fault injector of a run with faults (one for all its attempts: a fault acts once)."""
    if not settings.faults:
        return None
    from pr2_assembly.simulation import FaultInjector

    return FaultInjector(settings.faults, settings.seed)


def assemble(
    task: Task,
    settings: Settings,
    backend: Backend,
    progress: Callable = log.info,
    on_step: Callable | None = None,
    report: AssemblyReport | None = None,
) -> AssemblyReport:
    """Plan the order, the part paths and the arm motions, then execute them in simulation.

    A failed attempt (no path, no arm motion, or a step that failed or ended out of tolerance in
    simulation) is retried from the initial state with another seed, up to ``settings.attempts``;
    a lost node (:class:`NodeLostError`) ends the run. ``report`` (filled in place, so a caller
    that is interrupted still has the steps done so far) defaults to a new one. A free-flying task
    (no robot) stops after object planning.
    ``on_step(k, step, motion[, station])`` is called after each executed step (k from 1; the
    step's ``StepMotion``; the station it ran from when the robot has a base plan), e.g. to draw
    the step's picture (and one of the base where it drove for the step).
    """
    if task.robot is None and settings.stop_after != "task":  # free-flying: object paths only
        settings = replace(settings, stop_after="object")
    report = report or AssemblyReport(task=task.name, seed=settings.seed)
    began = time.perf_counter()  # the run's time limit counts task planning too
    try:
        with wall_cap(_wall_left(settings, began), "the run (--time-limit)"):
            order = _timed(
                report, "task", lambda: backend.plan_task(settings.method, settings.task_time_budget_s)
            )
    except (NodeLostError, WallCapError) as exc:
        return _fail(report, str(exc), exc.code)
    report.task_plan = order
    progress(f"task planning ({settings.method}): {order.message}")
    if not order.success:
        return _fail(report, f"task planning: {order.message}", order.error_code)
    steps = list(order.steps)
    report.order = [s.part for s in steps]
    report.steps = [StepReport(part=s.part, stage=s.stage) for s in steps]
    if settings.stop_after == "task":
        return replace(report, success=True, message="stopped after task planning")
    injector = _injector(settings)
    for attempt in range(max(1, settings.attempts)):
        seed = settings.seed + 1000 * attempt
        tried = _within_limit(settings, began)
        if tried is None:
            spent = f"{WALL_CAP_NOTE}: the time limit of {settings.time_limit_s:.1f} s was spent"
            return _fail(report, spent, ErrorCode.TIMEOUT)
        report.retries = attempt
        report.steps = [StepReport(part=s.part, stage=s.stage) for s in steps]
        with wall_cap(_wall_left(settings, began), "the run (--time-limit)"):
            done = _attempt_recorded(backend, report, tried, steps, seed, (progress, on_step, injector))
        if done or report.error_code == ErrorCode.NODE_LOST or is_wall_cap(report.message):
            return report
        if attempt + 1 < settings.attempts:
            progress(f"attempt {attempt + 1} failed ({report.message}); retrying with another seed")
    return report


def _wall_left(settings: Settings, began: float) -> float:
    """Wall seconds of the run's time limit left (infinite without one)."""
    if settings.time_limit_s is None:
        return math.inf
    return settings.time_limit_s - (time.perf_counter() - began)


def _within_limit(settings: Settings, began: float) -> Settings | None:
    """The settings of the next attempt within the run's time limit (None once it is spent).

    The limit is wall time, so it only caps the attempt (:func:`wall_cap`); it shrinks no
    planning budget, which would make the plan depend on the machine's speed."""
    return None if _wall_left(settings, began) <= 0.0 else settings


def _attempt_recorded(backend, report: AssemblyReport, settings: Settings, steps, seed: int, hooks) -> bool:
    """:func:`_attempt`, with its entry appended to ``report.attempts`` however it ends."""
    report.object_plan = report.arm_plan = report.base_plan = None
    try:
        ok = _attempt(backend, report, settings, steps, seed, hooks)
    except NodeLostError as exc:  # no retry: the graph cannot serve another attempt
        _fail(report, str(exc), exc.code)
        ok = False
    except WallCapError as exc:  # no retry: another seed would be a different plan, not a faster one
        _fail(report, str(exc), exc.code)
        ok = False
    except BaseException:  # KeyboardInterrupt: the caller reports the run as interrupted
        report.attempts.append(attempt_entry(report, seed, settings, "interrupted"))
        raise
    report.attempts.append(attempt_entry(report, seed, settings))
    return ok


def attempt_entry(report: AssemblyReport, seed: int, settings: Settings, message: str = "") -> dict:
    """One attempt for report.json: seed, the last stage it reached, outcome, its steps."""
    objects, arms = report.object_plan, report.arm_plan
    if arms is None:
        stage = "object" if objects is not None else "task"
    else:
        stage = "sim" if arms.success and settings.simulate and settings.stop_after is None else "arm"
    failed = arms if arms is not None else objects
    return {
        "attempt": len(report.attempts) + 1,
        "seed": seed,
        "stage": stage,
        "success": bool(report.success) and not message,
        "message": message or report.message,
        "error_code": int(report.error_code),
        "paths_planned": len(objects.paths) if objects is not None else 0,
        "motions_planned": len(arms.motions) if arms is not None else 0,
        "failed_part": failed.failed_part if failed is not None and not failed.success else "",
        "steps": [vars(s).copy() for s in report.steps],
    }


def _attempt(backend, report: AssemblyReport, settings: Settings, steps, seed: int, hooks) -> bool:
    """One plan-and-execute attempt; fills ``report`` and returns its success. ``hooks``:
    (progress, on_step, fault injector or None)."""
    progress = hooks[0]
    planned = _plan_motion(backend, report, settings, steps, seed, progress)
    if report.base_plan is not None and len(report.base_plan.steps) > len(steps):  # split steps
        steps = list(report.base_plan.steps)
        report.steps = [StepReport(part=s.part, stage=s.stage, message=s.reason) for s in steps]
    if not planned:
        failed = next(p for p in (report.arm_plan, report.object_plan, report.base_plan) if p is not None)
        _fail(report, f"planning failed (seed {seed}): {failed.message}", failed.error_code)
        return False
    _record_plan(report)
    if settings.stop_after in ("object", "arm") or not settings.simulate:
        report.success, report.error_code = True, int(ErrorCode.SUCCESS)  # a retry's success
        report.message = f"planned; stopped after {settings.stop_after or 'arm'} planning"
        return True
    report.recovery_failure, report.recovery_plans = "", []  # this attempt's only
    _execute(backend, report, settings, steps, seed, hooks)
    return _finish(report, backend, settings).success


def _finish(report: AssemblyReport, backend, settings: Settings) -> AssemblyReport:
    """Judge every part against its goal with the run's tolerances (not the simulator's defaults)."""
    report.final = backend.evaluate(settings.position_tolerance_m, settings.orientation_tolerance_rad)
    bad = [r["part"] for r in report.final if not r["success"]]
    failed_step = next((s for s in report.steps if not s.executed), None)
    if bad:
        detail = (
            f" (step {failed_step.part}: {failed_step.message})"
            if failed_step and failed_step.message
            else ""
        )
        if report.recovery_failure:  # the reason no recovery could fix it comes first
            detail = f" ({report.recovery_failure})"
        return _fail(report, f"out of tolerance: {', '.join(bad)}{detail}", ErrorCode.OUT_OF_TOLERANCE)
    report.success, report.message, report.error_code = (
        True,
        f"all {len(report.final)} parts within tolerance",
        0,
    )
    return report
