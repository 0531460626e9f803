"""Execution with monitoring and recovery: replan the rest from the state the world is in.

:func:`execute` runs the steps segment by segment (the same simulator calls as running a step's
motion whole) and, after every segment, lets :class:`~.monitor.Monitor` compare the simulated
state with the plan. On an event the step's remaining segments still run (the arms end where the
plan put them), the parts settle, and :func:`.replanning.replan` plans the rest again from the
simulator's state through the same stages: the task planner on the task whose parts start where they lie
(a part that has to be taken off again, e.g. one resting on a part to re-seat, is parked by it),
minus the parts already at their goal (a task without a parking lot may park where the parts
lay at the start: :func:`with_parking`; when a lot is full, :mod:`.parking`'s fallbacks), then
object and arm planning with the arms starting where they are; when those find no motion for a
fallen part, again with the re-grasp rules of :mod:`.regrasp`. Execution goes on with the new
plan.

Bounded: at most ``Settings.max_recoveries`` per run, none after ``Settings.run_time_limit_s``,
and never twice for the same event (kind and part). Each recovery is a
``report.recoveries`` entry ``{step, event, part, error_mm, replanned_s, outcome}``; every event
is in ``report.events`` and in the log as it happens. A part that cannot be reached or moved
where it lies ends the run with a message that says so; the report keeps everything done.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.model.errors import NodeLostError
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.pipeline import replan_motions, replanning, slide, stations
from pr2_assembly.pipeline.monitor import Monitor
from pr2_assembly.pipeline.report import StepReport, error_text, rounded_error
from pr2_assembly.robot.robot_model import HOME_POSITIONS

RECOVERY_SEED_STRIDE = 100  # recovery n plans with seed + 100 n (other paths than the attempt's)


@dataclass
class Run:
    """What execution needs between rounds (the pipeline's objects and the live state)."""

    backend: object
    report: object
    settings: object
    progress: object
    on_step: object
    timed: object
    injector: object = None
    seed: int = 0
    arm_q: dict = field(default_factory=lambda: dict(HOME_POSITIONS))  # where the arms are (rad)
    placed: dict = field(default_factory=dict)  # step number -> part, for the push fault
    seen: set = field(default_factory=set)  # (event kind, part) recovered from already
    arms_lost: str = ""  # why the arms are off the plan after an event (no known start)
    sliding: str = ""  # the part just slid, while its rest is replanned: no slide again (pipeline/slide.py)


def execute(run: Run, steps) -> None:
    """Execute ``steps`` (with ``report.arm_plan``'s motions), recovering from events."""
    backend, report = run.backend, run.report
    backend.reset()
    if run.injector is not None:  # a backend without inject_fault: the faults are not applied
        run.injector.send = getattr(backend, "inject_fault", None)
    # measured: where the base starts (it stands there until its first drive), then every drive
    report.base["sim_min_clearance_m"] = report.base_plan.start_clearance_m if report.base_plan else None
    tolerances = (run.settings.position_tolerance_m, run.settings.orientation_tolerance_rad)
    parts = getattr(getattr(backend, "task", None), "parts", ())  # a test double may have no task
    releases = {p.name: p.release for p in parts if p.push is not None}
    monitor = Monitor(backend.part_poses(), tolerances, releases)
    motions, done = list(report.arm_plan.motions), 0
    while True:
        events, done = _run_steps(run, monitor, steps, motions, done)
        if not events:
            break
        replanned = _recover(run, events, done)
        if replanned is None:
            break
        steps, motions = replanned
        monitor = Monitor(backend.part_poses(), tolerances, releases)
    _judge_recoveries(run)
    if run.injector is not None:
        schedule = getattr(backend, "faults", None)  # in process: what the simulator applied
        report.faults = run.injector.entries(schedule.log if schedule is not None else ())


def _run_steps(run: Run, monitor: Monitor, steps, motions, done: int) -> tuple[list, int]:
    """Execute until the end, a failure or an event; (events, steps executed in all so far).

    ``report.steps[done:]`` are the reports of ``steps``; the run's k counts from ``done + 1``.
    """
    report = run.report
    for offset, (step, motion) in enumerate(zip(steps, motions)):
        k, step_report = done + offset + 1, report.steps[done + offset]
        events, ok = _run_step(run, monitor, k, step, motion, step_report)
        if events:
            del report.steps[k:]  # the rest of this plan is replaced by the recovery's
            return events, k
        if not ok:
            run.progress(f"stopping: step {k} failed, {len(steps) - offset - 1} step(s) not executed")
            return [], k
        monitor.placed(step)
        run.placed[k] = step.part
        rest = _after_slide(run, monitor, k, step) if offset + 1 < len(steps) else None
        if rest is not None:
            return _run_steps(run, monitor, *rest, k)
    return [], done + len(steps)


def _after_slide(run: Run, monitor: Monitor, k: int, step):
    """After a slide (:mod:`.slide`), the rest planned again from where the part came to rest:
    friction leaves it some mm and degrees off the slid pose the pick was planned at, and an
    edge pinch over the table's rim then grips too little of it. (steps, motions), or None
    (a step that is no slide, or no plan: the rest goes on as planned from the slid pose)."""
    if step.reason != slide.SLIDE_REASON:
        return None
    monitor.expected[step.part] = run.backend.part_poses()[step.part]  # where it lies now
    spent = _bounds_spent(run)
    if spent:
        run.progress(f"after the slide of {step.part}: {spent}; going on as planned")
        return None
    seed = run.seed + RECOVERY_SEED_STRIDE * len(run.report.recoveries)
    run.sliding = step.part
    started = time.perf_counter()
    try:
        result = replanning.replan(run, seed)
    finally:
        run.sliding = ""
    if run.report.recoveries:
        run.report.recoveries[-1]["after_slide_s"] = round(time.perf_counter() - started, 3)
    if isinstance(result, str):
        run.progress(f"after the slide of {step.part}: {result}; going on as planned")
        return None
    steps, motions = result
    run.progress(f"after the slide of {step.part}: replanned {len(steps)} step(s) from where it came to rest")
    del run.report.steps[k:]
    run.report.steps += _planned_reports(steps, motions)
    if run.report.recoveries:
        run.report.recoveries[-1]["after_slide"] = [s.part for s in steps]
    return steps, motions


def _planned_reports(steps, motions) -> list:
    return [
        StepReport(part=s.part, stage=s.stage, planned=True, arm="+".join(m.arms))
        for s, m in zip(steps, motions)
    ]


def _run_step(run: Run, monitor: Monitor, k: int, step, motion, step_report) -> tuple[list, bool]:
    """Drive if the step has a new station, run the motion, settle, check; (events, ok)."""
    started, backend = time.perf_counter(), run.backend
    try:
        ok, message, slipped, events, poses = _drive_run_settle(run, monitor, k, step, motion, step_report)
    except NodeLostError as exc:  # a step failure that ends the run
        step_report.message = str(exc)
        run.progress(f"[{k}/{len(run.report.steps)}] {step.part}: {exc}")
        raise
    if ok and not events:
        last = len(motion.segments) - 1
        events = monitor.check(k, step, motion, last, poses, label="settle")
    for event in events:
        _record_event(run, event)
    pos, rot = pose_error(poses[step.part], step.target)
    step_report.executed, step_report.message = ok and not events, message
    if events:
        step_report.message = "; ".join(f"{e.kind} {e.part} {e.error_mm:.1f} mm" for e in events)
    step_report.slipped = step.part in slipped
    step_report.fastened_to = tuple(backend.fastened_to(step.part))
    step_report.position_error_m, step_report.orientation_error_rad = rounded_error(pos, rot)
    total = len(run.report.steps)
    run.progress(
        f"[{k}/{total}] {step.part} ({step.stage}, {step_report.arm}): {step_report.message}, "
        f"error {error_text(pos, rot)}, {time.perf_counter() - started:.1f} s"
    )
    _draw(run, k, step, motion, step_report.message if events else "")
    return events, ok


def _drive_run_settle(run: Run, monitor: Monitor, k: int, step, motion, step_report) -> tuple:
    """(ok, message, slipped parts, events, part poses after the parts settled)."""
    backend = run.backend
    ok, message = stations.drive_before(backend, run.report, k - 1, step_report, run.progress, run.timed)
    slipped, events = (), []
    if ok:
        ok, message, slipped, events = _segments(run, monitor, k, step, motion)
    run.timed("sim", backend.settle)
    return ok, message, slipped, events, backend.part_poses()


def _draw(run: Run, k: int, step, motion, note: str) -> None:
    """The step's picture (``on_step``), from its station when the robot has a base plan, its
    title naming the events seen in the step (``note``)."""
    if not run.on_step:
        return
    plan = run.report.base_plan
    extra = {"note": note} if note else {}
    if plan is None:
        run.on_step(k, step, motion, **extra)
        return
    run.on_step(k, step, motion, plan.stations[min(k, len(plan.stations)) - 1], **extra)


def _segments(run: Run, monitor: Monitor, k: int, step, motion) -> tuple:
    """The motion's segments one by one, checked after each; (ok, message, slipped, events).

    After an event the rest of the step's segments run unchecked, so the arms end where the
    plan put them (the start of the replanned motion)."""
    injector = run.injector if run.injector is not None and run.injector.send is not None else None
    if injector is not None:
        injector.start_step(k, motion, run.placed)
    for index, segment in enumerate(motion.segments):
        if injector is not None:
            injector.start_segment(index, segment)
        ok, message, slipped = _one_segment(run, motion, segment)
        poses = run.backend.part_poses()
        events = monitor.check(k, step, motion, index, poses, slipped)
        if events:
            return _finish_step(run, motion, index, slipped, events)
        if not ok and slipped and monitor.met_target(step, motion, index, poses):
            continue  # the carry ran to its end; the part lies placed: release it as planned
        if not ok:
            return False, message, slipped, []
    return True, "executed", (), []


def _one_segment(run: Run, motion, segment) -> tuple[bool, str, tuple]:
    single = dataclasses.replace(motion, segments=(segment,))
    ok, message, slipped = run.timed("sim", lambda: run.backend.execute_motion(single))
    if segment.trajectory is not None:  # tracked within the path tolerance, or it failed
        trajectory = segment.trajectory
        run.arm_q.update(zip(trajectory.joint_names, np.asarray(trajectory.positions[-1]).tolist()))
    return ok, message, slipped


def _finish_step(run: Run, motion, index: int, slipped, events) -> tuple:
    for event in events:
        run.progress(event.text())
    for segment in motion.segments[index + 1 :]:
        ok, message, more = _one_segment(run, motion, segment)
        if not ok and more:  # a slip: the arms followed the plan to its end, the part left the
            run.progress(f"{message} after the {events[0].kind} of {events[0].part}")  # hand
            slipped = (*slipped, *more)  # (kit_chair seed 4 push@2): replanned from where it lies
            continue
        if not ok:  # the arms are off the plan: nothing can start from a known state
            run.arms_lost = f"after {events[0].kind} of {events[0].part} the arms left the plan: {message}"
            return False, message, slipped, events
    return True, "executed", slipped, events


def _record_event(run: Run, event) -> None:
    entry = {"attempt": run.report.retries + 1, **event.as_dict()}
    run.report.events.append({**entry, "recovery": len(run.report.recoveries) + 1})


def _recover(run: Run, events, k: int):
    """Replan after ``events`` seen in step ``k``; the new (steps, motions), or None (stop)."""
    report, first = run.report, events[0]
    entry = {
        "attempt": report.retries + 1,
        "step": k,
        "event": first.kind,
        "part": first.part,
        "error_mm": first.error_mm,
    }
    entry.update(replanned_s=0.0, outcome="")
    report.recoveries.append(entry)
    stop = run.arms_lost or _why_not(run, events)
    if stop:
        entry["outcome"] = f"not recovered: {stop}"
        return _stop(run, f"recovery {len(report.recoveries)}: {stop}")
    run.seen.update((e.kind, e.part) for e in events)
    started = time.perf_counter()
    seed = run.seed + RECOVERY_SEED_STRIDE * len(report.recoveries)
    result = replanning.replan(run, seed)
    entry["replanned_s"] = round(time.perf_counter() - started, 3)
    if isinstance(result, str):
        entry["outcome"] = f"not recovered: {result}"
        return _stop(run, f"recovery {len(report.recoveries)}: {result}")
    steps, motions = result
    entry["outcome"] = "replanned"
    entry["steps"] = [s.part for s in steps]
    run.progress(
        f"recovery {len(report.recoveries)}: replanned {len(steps)} step(s) from the current state "
        f"in {entry['replanned_s']:.1f} s: {', '.join(s.part for s in steps) or 'nothing left'}"
    )
    report.steps += _planned_reports(steps, motions)
    return steps, motions


def _why_not(run: Run, events) -> str:
    """Why no recovery may start now ('' when one may)."""
    report = run.report
    spent = _bounds_spent(run)
    if spent:
        return spent
    repeated = [e for e in events if (e.kind, e.part) in run.seen]
    if repeated:
        return f"{repeated[0].kind} of {repeated[0].part} again after recovering from it"
    if report.base_plan is not None and report.base_plan.moves:
        return "recovering a plan that drives the base is not supported"
    return ""


def _bounds_spent(run: Run) -> str:
    """Why the run's bounds allow no more replanning ('' when they do): the recoveries so far
    (``report.recoveries``) past ``--max-recoveries``, or its planning and simulation past the
    run's time limit. A slide's follow-up replan is part of the recovery that planned the
    slide, the same event: it is held to the time limit, and it cannot loop, since each slide
    step runs once and the part it slid is not slid again in its own follow-up.

    The time limit is wall time: once it is spent this raises WallCapError (the run ends with the
    cap's TIMEOUT), so whether a recovery runs never depends on the machine's speed."""
    report, settings = run.report, run.settings
    if len(report.recoveries) > settings.max_recoveries:
        return f"the run's {settings.max_recoveries} recoveries are spent"
    return replan_motions.spent(run)  # planning and simulation so far past --time-limit


def _stop(run: Run, message: str):
    run.progress(message)
    run.report.recovery_failure = message
    return None


def _judge_recoveries(run: Run) -> None:
    """A replanned recovery is ``recovered`` when every part ended within the tolerances."""
    tolerances = (run.settings.position_tolerance_m, run.settings.orientation_tolerance_rad)
    poses = run.backend.part_poses()
    within = replanning.within
    parts = run.backend.task.parts
    bad = [p.name for p in parts if not within(pose_error(poses[p.name], p.goal), tolerances)]
    for entry in run.report.recoveries:
        if entry["outcome"] == "replanned":
            entry["outcome"] = "recovered" if not bad else f"not recovered: {', '.join(bad)} off the goal"
