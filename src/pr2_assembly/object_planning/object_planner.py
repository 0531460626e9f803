"""Object planning (paper IV.C): a collision-free SE(3) path for each step of a task plan.

Each path has the shape the paper found natural: a straight *depart* along the step's removal
direction until the part has some room on every side, a free *transfer* planned by OMPL
(:mod:`.se3_planning`) and smoothed by its PathSimplifier, and a straight *insert*
along the step's approach direction from a pre-insertion pose into the target
(:mod:`.object_lines`). Obstacles are the scene's obstacles and every other part at
its current pose (placed or not yet moved).

The paths are planned for the robot (the paper's future work: couple the stages). For each
grasp/arm choice that holds the part at the fixed poses, in the arm planner's order, the
transfer keeps that arm's wrist inside its reach (:class:`reachability.CarryFilter`, a table
lookup in the validity callback), and the finished path must pass exact IK along its whole
length for that choice, as the arm planner will run it; else it is replanned (other seeds, then
the next choice).

The transfer is planned with the clearance margin, which also covers the motion between two
checks (at most ``CHECK_STEP_M`` of any point of the part, i.e. at most twice the margin). The
final path is interpolated to 1 cm / 2 deg; what the margin does not cover (pieces that are not
boxes, a margin below half the step) is re-checked against the unpadded geometry.

A free-flying task (``task.robot`` None: ``robot: none``, MSL folders) is planned without the
robot, and without straight lines at ends that have room. Every length above is the task's
(:mod:`pr2_assembly.object_planning.scale`): the PR2's values in metres for the PR2's worlds.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from pr2_assembly.model import Task, work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.plan_types import ObjectPlan, PartPath, Step
from pr2_assembly.object_planning.object_lines import StepError, plan_lines, straight_out, unit
from pr2_assembly.object_planning.object_transfer import StepStats, carried_path, free_path
from pr2_assembly.object_planning.part_probe import Scene, StepProbes
from pr2_assembly.object_planning.path_stats import (
    log_path,
    part_path,
    path_length,
    path_rotation,
    plan_stats,
)
from pr2_assembly.object_planning.piece_probe import least_clearance
from pr2_assembly.object_planning.request_checks import (
    check_endpoints,
    check_inside,
    check_settings,
    check_step,
)
from pr2_assembly.object_planning.scale import (
    CHECK_STEP_M,
    CLEARANCE_M,
    CONTACT_TOLERANCE_M,
    MIN_DEPART_M,
    MIN_INSERT_M,
    ROOM_M,
    Lengths,
)
from pr2_assembly.object_planning.screw_turn import screw_turn_for, screwed_lines
from pr2_assembly.object_planning.se3_planning import PLANNERS

_LOG = logging.getLogger(__name__)

__all__ = [
    "CHECK_STEP_M", "CLEARANCE_M", "CONTACT_TOLERANCE_M", "MIN_DEPART_M", "MIN_INSERT_M", "PLANNERS",
    "ROOM_M", "Scene", "approach_clear", "path_length", "path_rotation", "plan", "plan_step",
]  # fmt: skip

SEARCH_SHARE = 2.0  # a step's robot-aware search may take this many fair shares of the time left
MARGIN_FRACTIONS = (1.0, 0.0)  # of the task's clearance, tried in turn (free-flying tasks)


def resting_after(task: Task, step) -> np.ndarray:
    """Where ``step`` leaves its part for the steps after it (4, 4): at its target, or at its
    goal when the target is the release of a part the task pushes home (the arm planner's push
    follows the carry before the next step starts; left at the release, a drawer let go 7 cm
    out stood in the way of the fingers that carry the drawer above it in)."""
    part = task.part(step.part)
    if part.push is not None and np.allclose(step.target, part.release, atol=1e-9):
        return part.goal
    return step.target


def approach_clear(
    task: Task, part: str, target: np.ndarray, approach, world_poses: dict, scene: Scene | None = None
) -> bool:
    """True when ``part`` can back out of ``target`` (4, 4) along ``-approach`` (3,) in a line.

    The other parts stand at ``world_poses``; the line must end margin-clear within the
    straight-line limit, exactly as the insert phase of :func:`plan_step` requires.
    """
    scene = scene or Scene(task)
    probes = StepProbes.build(
        scene, world_poses, part, _paddings(task, scene.lengths.clearance, scene.lengths)
    )
    try:
        straight_out(probes, target, -unit(approach), scene.lengths.min_insert, "backing out")
    except StepError:
        return False
    return True


def line_tolerance(task: Task, lengths: Lengths) -> float:
    """Contact tolerance of straight lines and end poses (task units).

    The task's ``contact_tolerance_m``, capped by the planner's (box pieces shrink by it, and the
    shipped worlds' fitted holes were planned with 0.3 mm); measured triangle contacts and listed
    overlaps use the task's full value (:mod:`.part_probe`).
    """
    return min(task.contact_tolerance_m, lengths.contact_tolerance)


def _paddings(task: Task, clearance: float, lengths: Lengths) -> tuple[float, float, float]:
    return clearance, line_tolerance(task, lengths), lengths.room


def _plan_part(
    task: Task, step: Step, probes: StepProbes, settings: dict, stats: StepStats
) -> tuple[list, list]:
    """Poses and phases of one step; raises :class:`StepError`."""
    check_inside(task, {"start": step.start, "target": step.target})
    check_endpoints(probes, step)
    lines = plan_lines(probes, step.start, step.target, step.depart, step.approach, free=task.free_flying)
    lines = screwed_lines(probes, step.part, lines, settings.pop("screw_turn", None))
    check_inside(task, {"lift-off pose": lines.lift_off, "pre-insertion pose": lines.pre_insert})
    search_s = settings.pop("search_s", settings["time_budget_s"])
    if settings.pop("carry") and not task.free_flying:
        return carried_path(task, step, probes, lines, settings, stats, search_s)
    return free_path(task, step, probes, lines, settings, stats)


def margins(task: Task, clearance: float) -> tuple[float, ...]:
    """The clearance margins a step tries in turn: a free-flying task falls back to the exact check.

    The margin keeps a free-flying body off the obstacles where there is room; where the search
    with it finds nothing in its share of the time (a passage narrower than the body plus twice
    the margin), or where an end is closer to something than the margin, the search goes on with
    none (exact geometry, re-checked finely), so a free path that exists is found. An
    intermediate margin cost the narrow problems time in ``bench msl`` and saved none. A PR2
    task keeps its margin (the arms' carry relies on it).
    """
    if task.robot is not None or clearance <= 0.0:
        return (clearance,)
    return tuple(clearance * f for f in MARGIN_FRACTIONS)


def _plan_margins(task, step, world_poses, settings: dict, scene: Scene, stats) -> tuple:
    """``(poses, phases, probes, margin)`` of the step, planned with the margin, else with none.

    One search: with the margin first, going on with the exact check (the same trees) after a
    share of the time (:func:`object_transfer.free_path`); with the exact check from the start
    when an end is closer than the margin to something. Raises StepError.
    """
    ladder = list(margins(task, settings.pop("clearance_m")))
    built = [_probes_once(scene, world_poses, step.part, _paddings(task, c, scene.lengths)) for c in ladder]
    if len(built) > 1 and not (built[0]().margin.free(step.start) and built[0]().margin.free(step.target)):
        _LOG.info("%s: an end is closer than the margin %.4g; planning with %.4g", step.part, *ladder)
        built, ladder = built[1:], ladder[1:]
    settings = {**settings, "fallback": built[1]} if len(built) > 1 else settings
    poses, phases = _plan_part(task, step, built[0](), settings, stats)
    used = 1 if stats.relaxed else 0
    return poses, phases, built[used](), ladder[used]


def _probes_once(scene: Scene, world_poses: dict, part: str, paddings: tuple):
    """A function building the StepProbes on its first call and returning the same ones after."""
    return functools.cache(lambda: StepProbes.build(scene, world_poses, part, paddings))


def _plan_step(
    task, step, world_poses, settings: dict, scene: Scene
) -> tuple[PartPath | ObjectPlan, StepStats]:
    began, stats = time.perf_counter(), StepStats()
    deadline = work_clock.deadline(settings["time_budget_s"])
    if settings.pop("turn_threads", False):
        settings = {**settings, "screw_turn": screw_turn_for(task, step.part, world_poses)}
    try:
        poses, phases, probes, margin = _plan_margins(task, step, world_poses, settings, scene, stats)
    except StepError as failure:
        message = f"{step.part}: {failure}"
        _LOG.warning("object planning failed: %s", message)
        plan = ObjectPlan(
            False, message, failure.code, failed_part=step.part, planning_time_s=time.perf_counter() - began
        )
        return plan, stats
    path = part_path(step, poses, phases, settings["planner"], time.perf_counter() - began)
    stats.clearance = margin
    clearance = least_clearance(probes.exact, poses, deadline) if task.robot is None else math.nan
    return replace(path, clearance=clearance, margin=margin), stats


def plan_step(
    task: Task,
    step: Step,
    world_poses: dict[str, np.ndarray],
    *,
    planner: str = "RRTConnect",
    time_budget_s: float = 2.0,
    seed: int = 0,
    clearance_m: float | None = None,
    scene: Scene | None = None,
    carry: bool = True,
) -> PartPath | ObjectPlan:
    """Plan the path of one step's part among the obstacles and the other parts.

    Parameters
    ----------
    task : Task
    step : Step
        Part, start/target (4, 4) world poses, depart and approach unit vectors (3,).
    world_poses : dict
        Current (4, 4) world pose of every other part (missing parts: their initial pose).
    planner, time_budget_s, seed
        OMPL planner name (:data:`PLANNERS`), cap on its solve time (s), OMPL seed.
    clearance_m : float, optional
        Margin (task units) kept around the part during the transfer; default: the task's.
    scene : Scene, optional
        Pre-decomposed geometry of ``task`` (reused across the steps of one plan).
    carry : bool
        Keep the part where an arm can hold it (see :func:`plan`).

    Returns
    -------
    PartPath or ObjectPlan
        The path, or a failed ObjectPlan naming the part, the reason and an error code.

    Raises
    ------
    RequestError
        Unknown planner, unusable settings or a malformed step.
    """
    scene = scene or Scene(task)
    clearance_m = check_settings(planner, time_budget_s, clearance_m, scene.lengths)
    check_step(task, step)
    settings = {"planner": planner, "time_budget_s": time_budget_s, "seed": seed, "clearance_m": clearance_m}
    settings["carry"] = carry
    return _plan_step(task, step, world_poses, settings, scene)[0]


def _out_of_time(step: Step, k: int, n: int, budget: float, began: float, done: tuple) -> ObjectPlan:
    """The failed plan of a call whose work ``budget`` was spent before step ``k``; ``began``:
    the call's wall start time (the message has no busy-cores note: work does not slow down)."""
    paths, step_stats = done
    elapsed = time.perf_counter() - began
    message = f"{step.part}: the time budget of {budget:.2f} s was spent before step {k + 1}/{n}"
    _LOG.warning("object planning failed: %s", message)
    stats = plan_stats(paths, step_stats)
    return ObjectPlan(False, message, ErrorCode.TIMEOUT, tuple(paths), step.part, elapsed, stats=stats)


def plan(
    task: Task,
    steps: Sequence[Step],
    *,
    planner: str = "RRTConnect",
    time_budget_s: float = 5.0,
    seed: int = 0,
    clearance_m: float | None = None,
    carry: bool = True,
    turn_threads: bool = False,
) -> ObjectPlan:
    """Plan the path of every step in order; each moved part stays at its target afterwards.

    Parameters
    ----------
    task : Task
    steps : sequence of Step
        The task plan (prepare/parking steps and build steps alike).
    planner : str
        One of :data:`PLANNERS`.
    time_budget_s : float
        Work budget (work seconds, :mod:`pr2_assembly.model.work_clock`) of the whole call; each
        step's OMPL query gets what is left. The call's wall-clock safety cap is
        :func:`~pr2_assembly.model.work_clock.cap_for` of it.
    seed : int
        Seed of the call; step ``k`` seeds OMPL with a value derived from ``seed`` and ``k``.
    clearance_m : float, optional
        Margin (task units) kept around the moving part during the transfer; default: the task's.
    carry : bool
        Plan for the robot (:mod:`pr2_assembly.object_planning.object_transfer`): the transfer keeps the wrist
        of a grasp/arm choice inside the arm's reach, and the path must pass the arm planner's
        checks for that choice (IK along the whole path without branch jumps, arm collisions,
        approach and retreat), else it is repaired or replanned. A step without such a path in
        its share of the budget falls back to the plain path (``stats["parts"][k]["carrier"]``
        is empty then). False, or a free-flying task: the plain object planner (no robot).
    turn_threads : bool
        A part screwed by a thread into a partner at its goal turns about the thread's axis at
        its pitch over the insert's last centimetre (:mod:`.screw_turn`). Off by default: the
        arm planner has not been tried on such turns.

    Returns
    -------
    ObjectPlan
        ``paths`` in step order; on failure the paths planned so far, ``failed_part`` and an
        error code. ``stats`` holds validity checks, checks per second and length ratios.

    Raises
    ------
    RequestError
        Unknown planner, unusable settings or a malformed step.
    WallCapError
        The call's wall-clock safety cap passed (``ErrorCode.TIMEOUT``; the run fails).
    """
    began, scene = time.perf_counter(), Scene.of(task)
    clearance_m = check_settings(planner, time_budget_s, clearance_m, scene.lengths)
    for step in steps:
        check_step(task, step)
    options = {"planner": planner, "seed": seed, "clearance_m": clearance_m, "carry": carry}
    with work_clock.capped_call(time_budget_s, "object planning"):
        return _plan_steps(
            task, steps, (time_budget_s, began, scene), {**options, "turn_threads": turn_threads}
        )


def _plan_steps(task: Task, steps: Sequence[Step], call: tuple, options: dict) -> ObjectPlan:
    """:func:`plan`'s steps in order, each within what the call's work budget leaves; ``call``:
    (work budget s, wall start, Scene)."""
    (time_budget_s, began, scene), work_began = call, work_clock.units()
    planner = options["planner"]
    world_poses = {p.name: p.initial for p in task.parts}
    paths, step_stats = [], []
    for k, step in enumerate(steps):
        left = time_budget_s - work_clock.spent_s(work_began)
        if left <= 0.0:  # the budget bounds the whole call: no step starts once it is spent
            return _out_of_time(step, k, len(steps), time_budget_s, began, (paths, step_stats))
        settings = {
            **options,
            "time_budget_s": max(left, 1e-3),
            "seed": options["seed"] * 1009 + k,
            "search_s": SEARCH_SHARE * left / (len(steps) - k),  # leaves the later steps their time
        }
        result, stats = _plan_step(task, step, world_poses, settings, scene)
        step_stats.append(stats)
        if isinstance(result, ObjectPlan):
            elapsed = time.perf_counter() - began
            return replace(
                result, paths=tuple(paths), planning_time_s=elapsed, stats=plan_stats(paths, step_stats)
            )
        log_path(k + 1, len(steps), step, result)
        paths.append(result)
        world_poses[step.part] = resting_after(task, step)
    elapsed = time.perf_counter() - began
    message = f"{len(paths)} part paths in {elapsed:.2f} s ({planner})"
    stats = plan_stats(paths, step_stats)
    return ObjectPlan(True, message, ErrorCode.SUCCESS, tuple(paths), planning_time_s=elapsed, stats=stats)
