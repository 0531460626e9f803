"""The three planning stages plus execution, behind a small backend interface.

:class:`InProcessBackend` calls the library directly (no ROS master);
``pr2_assembly.ros.ros_backend.RosBackend`` calls the planner services and the simulator node.
:func:`assemble` runs the stages with retries (another seed means other paths and other
grasp/arm choices downstream), executes step by step, and returns an :class:`AssemblyReport`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from pr2_assembly import arm_planning, base_planning, object_planning, task_planning
from pr2_assembly.arm_planning import ArmPlan, StepMotion
from pr2_assembly.model import Task
from pr2_assembly.model.errors import AssemblyError, ErrorCode, NodeLostError, RequestError
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import ObjectPlan, TaskPlan
from pr2_assembly.pipeline import stations

log = logging.getLogger(__name__)
STAGES = ("task", "base", "object", "arm", "sim")


@dataclass(frozen=True)
class Settings:
    """Pipeline options. ``stop_after`` is one of ``task``, ``object``, ``arm`` or None (run all)."""

    seed: int = 0
    planner: str = "RRTConnect"
    method: str = "verified"
    object_time_budget_s: float = 8.0  # whole call; the bookshelf needs up to ~6 s on 2 busy cores
    base_time_budget_s: float = 5.0  # OMPL time per base drive
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0
    attempts: int = 3
    time_limit_s: float | None = None  # wall time the run's attempts share (object budgets shrink to it)
    stop_after: str | None = None
    simulate: bool = True
    position_tolerance_m: float = 0.01
    orientation_tolerance_rad: float = float(np.radians(3.0))

    def __post_init__(self):
        for name in ("position_tolerance_m", "orientation_tolerance_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):  # checked before anything runs
                raise RequestError(f"{name}: expected a positive tolerance, got {value}")


@dataclass
class StepReport:
    """What happened to one step (errors against the step's target after it was executed)."""

    part: str
    stage: str
    planned: bool = False
    executed: bool = False
    arm: str = ""
    slipped: bool = False
    position_error_m: float | None = None
    orientation_error_rad: float | None = None
    message: str = ""
    fastened_to: tuple[str, ...] = ()  # parts the simulator fixed this one to (connections)
    base_move: dict | None = None  # the drive and torso change made before this step


@dataclass
class AssemblyReport:
    """The run's outcome; :meth:`as_dict` is the report.json content.

    ``steps`` are the last attempt's; ``attempts`` has one entry per attempt (see
    :func:`attempt_entry`). ``run_id`` pairs the report with the run's plan.json.
    """

    task: str
    seed: int
    run_id: str = ""
    success: bool = False
    message: str = ""
    error_code: int = 0
    order: list = field(default_factory=list)
    steps: list = field(default_factory=list)
    timings_s: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    retries: int = 0
    final: list = field(default_factory=list)
    attempts: list = field(default_factory=list)
    base: dict = field(default_factory=dict)
    task_plan: TaskPlan | None = None
    base_plan: object = None
    object_plan: ObjectPlan | None = None
    arm_plan: ArmPlan | None = None

    def as_dict(self) -> dict:
        keys = ("run_id", "task", "seed", "success", "message", "error_code", "order", "retries", "final")
        keys += ("base",)
        out = {k: getattr(self, k) for k in keys}
        out["steps"] = [vars(s) for s in self.steps]
        out["attempts"] = list(self.attempts)
        out["timings_s"] = {k: round(v, 3) for k, v in self.timings_s.items()}
        return out


class InProcessBackend:
    """Planners and simulator called in this process (no ROS)."""

    def __init__(self, task: Task):
        self.task = task
        self.sim = None

    def plan_task(self, method: str) -> TaskPlan:
        return task_planning.plan(self.task, method=method)

    def plan_base(self, steps, seed: int, budget_s: float):
        return base_planning.plan(self.task, steps, seed=seed, time_budget_s=budget_s)

    def plan_object_paths(self, steps, planner: str, seed: int, budget_s: float, task=None) -> ObjectPlan:
        task = task or self.task  # a station's view of the task (pipeline.stations)
        return object_planning.plan(task, steps, planner=planner, time_budget_s=budget_s, seed=seed)

    def plan_arm_motion(
        self, steps, paths, seed: int, vel: float, acc: float, task=None, **options
    ) -> ArmPlan:
        """``options``: ``held``, ``hold_last``, ``start_q`` of :func:`arm_planning.plan`."""
        return arm_planning.plan(
            task or self.task,
            steps,
            paths,
            seed=seed,
            velocity_scaling=vel,
            acceleration_scaling=acc,
            **options,
        )

    def execute_base(self, request) -> tuple[bool, str, np.ndarray]:
        """Drive the base and torso; the base poses (M, 3) it went through."""
        try:
            result, track = self.sim.execute_base(request)
        except AssemblyError as exc:
            return False, f"base: rejected by the simulator: {exc}", np.zeros((0, 3))
        return result.success, result.message, track

    def reset(self) -> None:
        from pr2_assembly.simulation import Simulation

        self.sim = Simulation(self.task) if self.sim is None else self.sim
        self.sim.reset()

    def execute_motion(self, motion: StepMotion) -> tuple[bool, str, tuple[str, ...]]:
        """Run a step's segments in order: gripper commands, then the trajectory of its arms."""
        try:
            for segment in motion.segments:
                for command in segment.gripper:
                    self.sim.command_gripper(command.side, command.position_m, command.max_effort_n)
                if segment.trajectory is not None:
                    result = self.sim.execute_many(list(segment.per_arm().values()))
                    if not result.success:
                        return False, f"{segment.kind}: {result.message}", result.slipped_parts
        except AssemblyError as exc:  # the simulator refused a command (e.g. the arm is off its path)
            return False, f"{segment.kind}: rejected by the simulator: {exc}", ()
        return True, "executed", ()

    def settle(self) -> None:
        self.sim.run_until_settled()

    def fastened_to(self, part: str) -> tuple[str, ...]:
        return self.sim.fastened.get(part, ())

    def part_poses(self) -> dict:
        return self.sim.part_poses()

    def evaluate(self, position_tolerance_m: float, orientation_tolerance_rad: float) -> list:
        return [vars(r) for r in self.sim.evaluate(position_tolerance_m, orientation_tolerance_rad)]


def _timed(report: AssemblyReport, stage: str, call: Callable):
    started = time.perf_counter()
    try:
        return call()
    finally:
        report.timings_s[stage] += time.perf_counter() - started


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


def _execute(backend, report: AssemblyReport, steps, progress, on_step) -> None:
    """Execute the steps in order, driving the base to a step's station first when it has a new
    one; stop at the first that fails (the arms are then off the plan)."""
    backend.reset()
    motions = list(report.arm_plan.motions)
    timed = lambda stage, call: _timed(report, stage, call)  # noqa: E731
    # measured: where the base starts (it stands there until its first drive), then every drive
    report.base["sim_min_clearance_m"] = report.base_plan.start_clearance_m if report.base_plan else None
    for k, (step, motion, step_report) in enumerate(zip(steps, motions, report.steps), start=1):
        started = time.perf_counter()
        try:
            ok, message = stations.drive_before(backend, report, k - 1, step_report, progress, timed)
            slipped = ()
            if ok:
                ok, message, slipped = _timed(report, "sim", lambda m=motion: backend.execute_motion(m))
            _timed(report, "sim", backend.settle)
            pos, rot = pose_error(backend.part_poses()[step.part], step.target)
        except NodeLostError as exc:  # a step failure that ends the run
            step_report.message = str(exc)
            progress(f"[{k}/{len(steps)}] {step.part}: {exc}")
            raise
        step_report.executed, step_report.message = ok, message
        step_report.slipped = step.part in slipped
        step_report.fastened_to = tuple(backend.fastened_to(step.part))
        step_report.position_error_m, step_report.orientation_error_rad = round(pos, 5), round(rot, 5)
        elapsed = time.perf_counter() - started
        progress(
            f"[{k}/{len(steps)}] {step.part} ({step.stage}, {step_report.arm}): {message}, "
            f"error {pos * 1000:.1f} mm / {np.degrees(rot):.2f} deg, {elapsed:.1f} s"
        )
        if on_step:
            station = report.base_plan.stations[k - 1] if report.base_plan is not None else None
            on_step(k, step, motion, station) if station is not None else on_step(k, step, motion)
        if not ok:
            progress(f"stopping: step {k} failed, {len(steps) - k} step(s) not executed")
            return


def assemble(
    task: Task,
    settings: Settings,
    backend,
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
    try:
        order = _timed(report, "task", lambda: backend.plan_task(settings.method))
    except NodeLostError as exc:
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
    began = time.perf_counter()
    for attempt in range(max(1, settings.attempts)):
        seed = settings.seed + 1000 * attempt
        tried = _within_limit(settings, began)
        if tried is None:
            return _fail(
                report, f"the time limit of {settings.time_limit_s:g} s was spent", ErrorCode.TIMEOUT
            )
        report.retries = attempt
        report.steps = [StepReport(part=s.part, stage=s.stage) for s in steps]
        done = _attempt_recorded(backend, report, tried, steps, seed, (progress, on_step))
        if done or report.error_code == ErrorCode.NODE_LOST:
            return report
        if attempt + 1 < settings.attempts:
            progress(f"attempt {attempt + 1} failed ({report.message}); retrying with another seed")
    return report


def _within_limit(settings: Settings, began: float) -> Settings | None:
    """The settings of the next attempt within the run's time limit (None once it is spent)."""
    if settings.time_limit_s is None:
        return settings
    left = settings.time_limit_s - (time.perf_counter() - began)
    if left <= 0.0:
        return None
    return replace(settings, object_time_budget_s=min(settings.object_time_budget_s, left))


def _attempt_recorded(backend, report: AssemblyReport, settings: Settings, steps, seed: int, hooks) -> bool:
    """:func:`_attempt`, with its entry appended to ``report.attempts`` however it ends."""
    report.object_plan = report.arm_plan = report.base_plan = None
    try:
        ok = _attempt(backend, report, settings, steps, seed, *hooks)
    except NodeLostError as exc:  # no retry: the graph cannot serve another attempt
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


def _attempt(
    backend, report: AssemblyReport, settings: Settings, steps, seed: int, progress, on_step
) -> bool:
    """One plan-and-execute attempt; fills ``report`` and returns its success."""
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
    _execute(backend, report, steps, progress, on_step)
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
        return _fail(report, f"out of tolerance: {', '.join(bad)}{detail}", ErrorCode.OUT_OF_TOLERANCE)
    report.success, report.message, report.error_code = (
        True,
        f"all {len(report.final)} parts within tolerance",
        0,
    )
    return report
