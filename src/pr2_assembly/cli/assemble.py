"""``rosrun pr2_assembly assemble --task worlds/table --out out/table``: plan and simulate a task.

Goes through the planners' ROS services when a ROS graph with them is up (or ``--ros``), in process
otherwise. Writes ``<out>/report.json`` and ``<out>/plan.json`` atomically, with one run id, while
holding ``<out>/.lock``, and, unless ``--no-images``, the step images in ``<out>/images`` (the same
with either backend, drawn off-screen beside the run: :class:`pr2_assembly.pipeline.StepImages`).
Exit 0 only when every part ends within tolerance (or, with ``--stop-after``, when that stage
succeeded); 1 when the run failed (report written); 2 for bad input (one line, nothing written);
130 when interrupted (Ctrl-C: report "interrupted" written). A free-flying task (``robot: none``,
an MSL folder) stops after object planning: plan.json holds its paths.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import logging
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

from pr2_assembly.model import PACKAGE_ROOT, load_task, resolve_task_folder
from pr2_assembly.model.errors import AssemblyError, ErrorCode, RequestError
from pr2_assembly.pipeline import (
    AssemblyReport,
    InProcessBackend,
    OutputFolder,
    Settings,
    assemble,
    error_mm_deg,
    plan_dict,
)

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a Ctrl-C


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="assemble", description=__doc__)
    parser.add_argument("--task", required=True, help="task folder, e.g. worlds/table")
    parser.add_argument("--out", default="", help="output folder (default out/<task>)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--planner", default="RRTConnect", help="OMPL planner of the part paths (not PRM: not reproducible)"
    )
    parser.add_argument("--method", default="verified", choices=("heuristic", "verified"))
    parser.add_argument("--stop-after", choices=("task", "object", "arm"))
    parser.add_argument("--no-sim", action="store_true", help="plan only")
    parser.add_argument("--no-images", action="store_true")
    parser.add_argument("--attempts", type=int, default=3, help="plan-and-execute attempts with other seeds")
    parser.add_argument(
        "--task-budget",
        type=float,
        default=10.0,
        help="work s (counted work), whole task-planning search (default 10)",
    )
    parser.add_argument(
        "--object-budget",
        type=float,
        default=8.0,
        help="work s (counted work), whole object-planning call (default 8)",
    )
    parser.add_argument(
        "--base-budget",
        type=float,
        default=5.0,
        help="work s (counted work), OMPL search of each base drive (default 5)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="wall s, caps all attempts of the run: past it the run fails (TIMEOUT)",
    )
    parser.add_argument("--position-tolerance", type=float, default=0.01, help="m (default 0.01)")
    parser.add_argument("--orientation-tolerance", type=float, default=3.0, help="degrees (default 3)")
    parser.add_argument(
        "--inject",
        default="",
        help="faults on purpose, comma-separated: slip@STEP, drop@STEP, push@STEP[:N], offset@STEP:MM",
    )
    parser.add_argument(
        "--max-recoveries", type=int, default=3, help="replans from the simulated state per run (default 3)"
    )
    parser.add_argument(
        "--ros", action="store_true", help="require the ROS graph (planner services, simulator)"
    )
    parser.add_argument(
        "--turn-threads",
        action="store_true",
        help="a screwed part turns about its thread at the measured pitch over its last centimetre",
    )
    return parser.parse_args([a for a in argv if not a.startswith("__")])  # roslaunch adds __name:= etc.


def _backend(args, task):
    from_ros = args.ros
    if not from_ros:
        try:
            import rosgraph

            from_ros = rosgraph.is_master_online() and _services_up()
        except ImportError:
            from_ros = False
    if not from_ros:
        return InProcessBackend(task)
    from pr2_assembly.ros.ros_backend import RosBackend

    return RosBackend(task)


def _step_images(args, settings: Settings, task, out: Path, backend):
    """The step-image recorder of a run that executes (None with --no-images or without sim)."""
    if args.no_images or not settings.simulate or settings.stop_after:
        return None
    from pr2_assembly.pipeline import StepImages

    images = StepImages(task, out / "images", backend.part_poses)
    images.start()
    return images


def _services_up() -> bool:
    import rosservice

    return "/task_planner/plan_task" in (rosservice.get_service_list() or [])


class _CtrlC:
    """SIGINT handler: raises KeyboardInterrupt, as Python's own, and remembers it was pressed.

    Python raises a Ctrl-C wherever the main thread is; code run from C without a way back (a
    PyODE or FCL callback, a finalizer, a gc callback) prints and drops it, and the run went on.
    The progress messages, sent after every stage and step, raise it again there.
    """

    def __init__(self):
        self.pressed = False

    def __call__(self, _signum, _frame):
        self.pressed = True
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.pressed:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def installed(self):
        """Handle SIGINT meanwhile, where Python's own handler would (the main thread, not ignored)."""
        main = threading.current_thread() is threading.main_thread()
        if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
            yield
            return
        signal.signal(signal.SIGINT, self)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)


def _progress(started: float, ctrl_c: _CtrlC):
    def say(message: str) -> None:
        print(f"[{time.perf_counter() - started:7.1f} s] {message}", flush=True)
        ctrl_c.check()  # a dropped Ctrl-C stops the run here at the latest

    return say


def _summary(report) -> str:
    lines = [
        f"{'part':18s} {'stage':8s} {'arm':11s} {'executed':8s} {'slipped':7s} {'err_mm':>7s} {'err_deg':>7s}"
        f"  base move before"
    ]
    for s in report.steps:
        err = (
            ""
            if s.position_error_m is None
            else "{:7.1f} {:7.2f}".format(*error_mm_deg(s.position_error_m, s.orientation_error_rad))
        )
        lines.append(
            f"{s.part:18s} {s.stage:8s} {s.arm:11s} {s.executed!s:8s} {s.slipped!s:7s} {err}{_base(s)}"
        )
    times = ", ".join(f"{k} {v:.1f} s" for k, v in report.timings_s.items())
    clearance = report.base.get("sim_min_clearance_m")
    if clearance is not None:
        lines.append(f"base: {len(report.base['moves'])} move(s), min clearance {clearance * 1000:.0f} mm")
    for r in report.recoveries:
        lines.append(
            f"recovery: step {r['step']} {r['event']} {r['part']} {r['error_mm']:.1f} mm: {r['outcome']}"
        )
    lines.append(
        f"{'SUCCESS' if report.success else 'FAILED'}: {report.message} ({times}; retries {report.retries})"
    )
    return "\n".join(lines)


def _base(step) -> str:
    move = step.base_move
    if not move:
        return ""
    torso = f", torso {move['torso_from_m']:.3f} -> {move['torso_to_m']:.3f} m" if move["torso_s"] else ""
    return f"  drive {move['drive_length_m']:.2f} m to {move['to']}{torso}"


def _check(args) -> None:
    for name in ("position_tolerance", "orientation_tolerance"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise RequestError(f"--{name.replace('_', '-')}: expected a positive number, got {value}")
    if args.max_recoveries < 0:
        raise RequestError(f"--max-recoveries: expected 0 or more, got {args.max_recoveries}")
    if args.attempts < 1:
        raise RequestError(f"--attempts: expected at least 1, got {args.attempts}")
    for name in ("task_budget", "object_budget", "base_budget"):
        budget = getattr(args, name)
        if not (math.isfinite(budget) and budget > 0):
            flag = "--" + name.replace("_", "-")
            raise RequestError(f"{flag}: expected a positive number of seconds, got {budget}")
    limit = args.time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise RequestError(f"--time-limit: expected a positive number of seconds, got {limit}")


def _faults(text: str) -> tuple:
    """``--inject``'s faults (checked before anything runs; the simulator is imported only then)."""
    if not text:
        return ()
    from pr2_assembly.simulation import parse_faults

    return parse_faults(text)


def run(args) -> int:
    _check(args)
    ctrl_c = _CtrlC()
    say = _progress(time.perf_counter(), ctrl_c)
    task = load_task(resolve_task_folder(args.task))
    out = Path(args.out) if args.out else PACKAGE_ROOT / "out" / task.name
    if task.robot is None and args.stop_after in ("arm", None):
        say(f"task {task.name} is free-flying (no robot): stopping after object planning")
    settings = Settings(
        task_time_budget_s=args.task_budget,
        object_time_budget_s=args.object_budget,
        base_time_budget_s=args.base_budget,
        seed=args.seed,
        planner=args.planner,
        method=args.method,
        stop_after=args.stop_after,
        simulate=not args.no_sim,
        attempts=args.attempts,
        time_limit_s=args.time_limit,
        position_tolerance_m=args.position_tolerance,
        orientation_tolerance_rad=math.radians(args.orientation_tolerance),
        max_recoveries=args.max_recoveries,
        faults=_faults(args.inject),
        turn_threads=args.turn_threads,
    )
    with OutputFolder(out) as folder:  # before any work: a bad or busy --out fails here
        report = AssemblyReport(task=task.name, seed=args.seed, run_id=folder.run_id)
        try:
            with ctrl_c.installed():
                return _assemble(args, task, settings, folder, report, say)
        except KeyboardInterrupt:
            return _interrupted(folder, report)
        except SystemError as error:
            if not _from_ctrl_c(error):
                raise
            return _interrupted(folder, report)


def _from_ctrl_c(error: BaseException) -> bool:
    """True for an error a Ctrl-C caused: numba's dispatcher turns a KeyboardInterrupt raised
    while its compiled code runs Python (unpickling a constant) into ``SystemError: CPUDispatcher
    (...) returned a result with an exception set``, raised from the KeyboardInterrupt."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _assemble(args, task, settings: Settings, folder: OutputFolder, report: AssemblyReport, say) -> int:
    backend = _backend(args, task)
    say(f"task {task.name}: {_parts_text(task)}, backend {type(backend).__name__}, seed {args.seed}")
    images = _step_images(args, settings, task, folder.path, backend)
    try:
        report = assemble(
            task, settings, backend, progress=say, on_step=images and images.on_step, report=report
        )
    except BaseException:
        if images:
            images.close()  # no render worker outlives the run (Ctrl-C included)
        raise
    written = folder.write_pair(plan_dict(report), report.as_dict())
    if images:
        frames = images.finish(report.success)
        say(f"{len(frames)} step images in {folder.path / 'images'}")
    print(_summary(report))
    print(f"wrote {written}")
    return 0 if report.success else 1


def _parts_text(task) -> str:
    """``"6 parts (pedestal already at its goal: it stays put)"``: why the plan has fewer steps."""
    still = [p.name for p in task.parts if not p.needs_move]
    if not still:
        return f"{len(task.parts)} parts"
    where = "its goal: it stays" if len(still) == 1 else "their goals: they stay"
    return f"{len(task.parts)} parts ({', '.join(still)} already at {where} put)"


def _interrupted(folder: OutputFolder, report: AssemblyReport) -> int:
    """Ctrl-C: the report of what was done so far, marked interrupted (a second Ctrl-C is ignored)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    report.success, report.message, report.error_code = False, "interrupted", int(ErrorCode.INTERRUPTED)
    try:
        written = folder.write_pair(plan_dict(report), report.as_dict())
    finally:
        signal.signal(signal.SIGINT, previous)
    print(f"interrupted: wrote {written}", file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv=None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except AssemblyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before the output folder was taken: nothing to report
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def command() -> None:
    """The ``assemble`` command (scripts/assemble): :func:`main`, then exit with its code.

    After a Ctrl-C the report is written and the user wants the prompt back: the process ends
    after its exit handlers (logging, multiprocessing's semaphores of the image workers) but
    without the interpreter's teardown, which frees every mesh, BVH and cache one by one (0.4 s
    for the table, more for a large task).
    """
    code = main()
    if code == EXIT_INTERRUPTED:
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise SystemExit(code)
