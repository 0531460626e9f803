"""Object planning (paper IV.C): a collision-free SE(3) path for each step of a task plan.

Each path has the shape the paper found natural: a straight *depart* along the step's removal
direction until the part has some room on every side, a free *transfer* planned by OMPL
(:mod:`pr2_assembly.se3_planning`) and smoothed by its PathSimplifier, and a straight *insert*
along the step's approach direction from a pre-insertion pose into the target. Obstacles are the
scene's obstacles and every other part at its current pose (placed or not yet moved).

The straight lines touch things (a board resting on the table, a leg in a hole with 0.5 mm
clearance), so they are checked with a small contact tolerance; the transfer is planned with the
clearance margin, which also covers the motion between two checks (at most ``CHECK_STEP_M`` of
any point of the part, i.e. at most twice the margin). The final path is interpolated to 1 cm /
2 deg and re-checked segment by segment against the unpadded geometry.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pr2_assembly import se3_planning
from pr2_assembly.errors import ErrorCode, RequestError
from pr2_assembly.geometry import densify, is_finite_pose, pose_error, rotation_angle
from pr2_assembly.part_probe import Scene, StepProbes, segment_free
from pr2_assembly.plan_types import ObjectPlan, PartPath, Step
from pr2_assembly.se3_planning import PLANNERS, check_planner
from pr2_assembly.task import Task

_LOG = logging.getLogger(__name__)

__all__ = ["PLANNERS", "Scene", "approach_clear", "path_length", "path_rotation", "plan", "plan_step"]

CLEARANCE_M = 0.005  # margin of the transfer phase (on every side of the part's boxes)
CONTACT_TOLERANCE_M = 3e-4  # straight lines: resting contact / fitted holes are not collisions
CHECK_STEP_M = 0.01  # OMPL motion checks: largest motion of any part point between two checks
RECHECK_STEP_M = 0.0025  # own re-check of the final path
LINE_STEP_M = 0.001  # sampling of the straight depart / insert lines
MIN_DEPART_M = 0.03
MIN_INSERT_M = 0.05
ROOM_M = 0.02  # the straight lines end where the part has this much room on every side
LINE_EXTRA_M = 0.02  # ... or, where it never has, this far beyond the first margin-clear pose
MAX_LINE_M = 0.40
WAYPOINT_STEP_M = 0.01
WAYPOINT_STEP_RAD = math.radians(2.0)


@dataclass
class _StepStats:
    checks: int = 0
    ompl_s: float = 0.0
    smoothed: bool = True


class _FailureError(Exception):
    """An expected planning failure of one part (turned into a failed ObjectPlan)."""

    def __init__(self, code: ErrorCode, reason: str):
        super().__init__(reason)
        self.code = code


def _paddings(clearance_m: float) -> tuple[float, float, float]:
    return clearance_m, CONTACT_TOLERANCE_M, ROOM_M


def _shifted(pose: np.ndarray, offset: np.ndarray) -> np.ndarray:
    out = pose.copy()
    out[:3, 3] += offset
    return out


def _straight_out(probes: StepProbes, pose: np.ndarray, direction: np.ndarray, min_m: float, what: str):
    """Length (m) of the straight move out of ``pose`` (see :meth:`StepProbes.line_out`)."""
    length, reason = probes.line_out(pose, direction, min_m, LINE_STEP_M, LINE_EXTRA_M, MAX_LINE_M)
    if length is None:
        raise _FailureError(ErrorCode.NO_PATH, f"{what} {reason}")
    return length


def approach_clear(
    task: Task, part: str, target: np.ndarray, approach, world_poses: dict, scene: Scene | None = None
) -> bool:
    """True when ``part`` can back out of ``target`` (4, 4) along ``-approach`` (3,) in a line.

    The other parts stand at ``world_poses``; the line must end margin-clear within
    ``MAX_LINE_M``, exactly as the insert phase of :func:`plan_step` requires.
    """
    probes = StepProbes.build(
        scene or Scene(task), world_poses, part, (CLEARANCE_M, CONTACT_TOLERANCE_M, ROOM_M)
    )
    try:
        _straight_out(probes, target, -_unit(approach), MIN_INSERT_M, "backing out")
    except _FailureError:
        return False
    return True


def _path_free(probes: StepProbes, poses: list, phases: list) -> bool:
    """Re-check every waypoint and segment: straight phases with contact tolerance, else exact."""
    if not probes.contact.free(poses[0]):
        return False
    for i in range(len(poses) - 1):
        straight = phases[i] == phases[i + 1] and phases[i] != "transfer"
        probe = probes.contact if straight else probes.exact
        step = LINE_STEP_M if straight else RECHECK_STEP_M
        if not segment_free(probe, poses[i], poses[i + 1], probes.radius, step):
            return False
    return True


def _assemble(start, depart_end, transfer: list, pre_insert, target) -> tuple[list, list]:
    """Densified poses and phase labels of depart + transfer + insert."""
    dense = [
        densify(seg, WAYPOINT_STEP_M, WAYPOINT_STEP_RAD)
        for seg in ([start, depart_end], transfer, [pre_insert, target])
    ]
    depart, middle, insert = dense[0], dense[1][1:-1], dense[2]
    poses = depart + middle + insert
    phases = ["depart"] * len(depart) + ["transfer"] * len(middle) + ["insert"] * len(insert)
    return poses, phases


def path_length(poses) -> float:
    """Sum of the translation distances (m) between consecutive poses (N, 4, 4)."""
    points = np.asarray(poses)[:, :3, 3]
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def path_rotation(poses) -> float:
    """Sum of the rotation angles (rad) between consecutive poses (N, 4, 4)."""
    return float(sum(rotation_angle(a[:3, :3], b[:3, :3]) for a, b in itertools.pairwise(poses)))


def _check_inside(task: Task, poses: dict) -> None:
    lower, upper = task.workspace
    for what, pose in poses.items():
        position = pose[:3, 3]
        if np.any(position < lower - 1e-9) or np.any(position > upper + 1e-9):
            reason = f"{what} {np.round(position, 3).tolist()} is outside the workspace"
            raise _FailureError(ErrorCode.OUT_OF_BOUNDS, reason)


def _check_endpoints(probes: StepProbes, step: Step) -> None:
    ends = (
        (step.start, "start", ErrorCode.START_IN_COLLISION),
        (step.target, "target", ErrorCode.GOAL_IN_COLLISION),
    )
    for pose, what, code in ends:
        if not probes.contact.free(pose):
            blockers = probes.blockers(pose, -CONTACT_TOLERANCE_M)
            raise _FailureError(code, f"{what} pose is in collision with {blockers}")


def _transfer(
    probes: StepProbes, task: Task, ends, settings: dict, stats: _StepStats
) -> se3_planning.TransferResult:
    fraction = se3_planning.resolution_fraction(*task.workspace, CHECK_STEP_M, probes.radius)
    result = se3_planning.plan_transfer(
        probes.margin.free_rt,
        ends[0],
        ends[1],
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
        raise _FailureError(ErrorCode.TIMEOUT if timeout else ErrorCode.NO_PATH, reason)
    return result


def _unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    return vector / np.linalg.norm(vector)


def _plan_part(
    task: Task, step: Step, probes: StepProbes, settings: dict, stats: _StepStats
) -> tuple[list, list]:
    """Poses and phases of one step; raises :class:`_FailureError`."""
    _check_inside(task, {"start": step.start, "target": step.target})
    _check_endpoints(probes, step)
    depart, approach = _unit(step.depart), _unit(step.approach)
    lift = _straight_out(probes, step.start, depart, MIN_DEPART_M, "lifting out of the start")
    back = _straight_out(probes, step.target, -approach, MIN_INSERT_M, "backing out of the target")
    depart_end, pre_insert = _shifted(step.start, lift * depart), _shifted(step.target, -back * approach)
    _check_inside(task, {"lift-off pose": depart_end, "pre-insertion pose": pre_insert})
    result = _transfer(probes, task, (depart_end, pre_insert), settings, stats)
    for transfer, smoothed in ((result.smoothed, True), (result.raw, False)):
        poses, phases = _assemble(step.start, depart_end, transfer, pre_insert, step.target)
        if _path_free(probes, poses, phases):
            stats.smoothed = smoothed
            return poses, phases
        _LOG.warning("%s: %s path failed the re-check", step.part, "smoothed" if smoothed else "raw")
    raise _FailureError(ErrorCode.NO_PATH, "the planned path failed the final collision re-check")


def _part_path(step: Step, poses: list, phases: list, planner: str, elapsed: float) -> PartPath:
    straight_length, straight_rotation = pose_error(step.start, step.target)
    return PartPath(
        part=step.part,
        poses=np.asarray(poses),
        phases=tuple(phases),
        length_m=path_length(poses),
        rotation_rad=path_rotation(poses),
        straight_length_m=straight_length,
        straight_rotation_rad=straight_rotation,
        planner=planner,
        planning_time_s=elapsed,
    )


def _check_settings(planner: str, time_budget_s: float, clearance_m: float) -> None:
    check_planner(planner)
    if not (math.isfinite(time_budget_s) and time_budget_s > 0.0):
        raise RequestError(f"time_budget_s must be a positive number of seconds, got {time_budget_s!r}")
    if not (0.0 <= clearance_m <= 0.05):
        raise RequestError(f"clearance_m must be in [0, 0.05] m, got {clearance_m!r}")


def _check_step(task: Task, step: Step) -> None:
    """Raise :class:`RequestError` for a step that cannot be planned at all."""
    if step.part not in {p.name for p in task.parts}:
        raise RequestError(f"step moves {step.part!r}, which is not a part of task {task.name}")
    for what in ("start", "target"):
        if not is_finite_pose(np.asarray(getattr(step, what), dtype=float)):
            raise RequestError(f"step {step.part}: {what} is not a finite rigid 4x4 pose")
    for what in ("depart", "approach"):
        vector = np.asarray(getattr(step, what), dtype=float)
        if vector.shape != (3,) or not np.all(np.isfinite(vector)) or np.linalg.norm(vector) < 1e-9:
            raise RequestError(f"step {step.part}: {what} must be a finite non-zero 3-vector")


def _plan_step(
    task, step, world_poses, settings: dict, scene: Scene
) -> tuple[PartPath | ObjectPlan, _StepStats]:
    began, stats = time.perf_counter(), _StepStats()
    clearance = settings.pop("clearance_m")
    try:
        probes = StepProbes.build(scene, world_poses, step.part, _paddings(clearance))
        poses, phases = _plan_part(task, step, probes, settings, stats)
    except _FailureError as failure:
        message = f"{step.part}: {failure}"
        _LOG.warning("object planning failed: %s", message)
        plan = ObjectPlan(
            False, message, failure.code, failed_part=step.part, planning_time_s=time.perf_counter() - began
        )
        return plan, stats
    return _part_path(step, poses, phases, settings["planner"], time.perf_counter() - began), stats


def plan_step(
    task: Task,
    step: Step,
    world_poses: dict[str, np.ndarray],
    *,
    planner: str = "RRTConnect",
    time_budget_s: float = 2.0,
    seed: int = 0,
    clearance_m: float = CLEARANCE_M,
    scene: Scene | None = None,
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
    clearance_m : float
        Margin (m) kept around the part during the transfer.
    scene : Scene, optional
        Pre-decomposed geometry of ``task`` (reused across the steps of one plan).

    Returns
    -------
    PartPath or ObjectPlan
        The path, or a failed ObjectPlan naming the part, the reason and an error code.

    Raises
    ------
    RequestError
        Unknown planner, unusable settings or a malformed step.
    """
    _check_settings(planner, time_budget_s, clearance_m)
    _check_step(task, step)
    settings = {"planner": planner, "time_budget_s": time_budget_s, "seed": seed, "clearance_m": clearance_m}
    return _plan_step(task, step, world_poses, settings, scene or Scene(task))[0]


def _plan_stats(paths: Sequence[PartPath], step_stats: Sequence[_StepStats]) -> dict:
    checks = sum(s.checks for s in step_stats)
    ompl_s = sum(s.ompl_s for s in step_stats)
    straight = sum(p.straight_length_m for p in paths)
    return {
        "validity_checks": checks,
        "ompl_time_s": ompl_s,
        "checks_per_s": checks / ompl_s if ompl_s > 0 else 0.0,
        "length_m": sum(p.length_m for p in paths),
        "straight_length_m": straight,
        "length_ratio": sum(p.length_m for p in paths) / straight if straight > 0 else float("nan"),
        "rotation_rad": sum(p.rotation_rad for p in paths),
        "straight_rotation_rad": sum(p.straight_rotation_rad for p in paths),
        "unsmoothed_paths": sum(not s.smoothed for s in step_stats[: len(paths)]),
        "parts": [
            {"part": p.part, "checks": s.checks, "ompl_time_s": s.ompl_s, "smoothed": s.smoothed}
            for p, s in zip(paths, step_stats)
        ],
    }


def _log_path(k: int, n: int, step: Step, path: PartPath) -> None:
    ratio = path.length_m / path.straight_length_m if path.straight_length_m > 1e-6 else float("nan")
    _LOG.info(
        "step %d/%d %s (%s): %.2f s, length %.3f m (straight %.3f, x%.2f), rotation %.0f deg (straight %.0f)",
        k, n, step.part, step.stage, path.planning_time_s, path.length_m, path.straight_length_m, ratio,
        math.degrees(path.rotation_rad), math.degrees(path.straight_rotation_rad),
    )  # fmt: skip


def plan(
    task: Task,
    steps: Sequence[Step],
    *,
    planner: str = "RRTConnect",
    time_budget_s: float = 5.0,
    seed: int = 0,
    clearance_m: float = CLEARANCE_M,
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
        Wall-time budget (s) of the whole call; each step's OMPL query gets what is left.
    seed : int
        Seed of the call; step ``k`` seeds OMPL with a value derived from ``seed`` and ``k``.
    clearance_m : float
        Margin (m) kept around the moving part during the transfer.

    Returns
    -------
    ObjectPlan
        ``paths`` in step order; on failure the paths planned so far, ``failed_part`` and an
        error code. ``stats`` holds validity checks, checks per second and length ratios.

    Raises
    ------
    RequestError
        Unknown planner, unusable settings or a malformed step.
    """
    _check_settings(planner, time_budget_s, clearance_m)
    for step in steps:
        _check_step(task, step)
    began, scene = time.perf_counter(), Scene(task)
    world_poses = {p.name: p.initial for p in task.parts}
    paths, step_stats = [], []
    for k, step in enumerate(steps):
        left = time_budget_s - (time.perf_counter() - began)
        settings = {
            "planner": planner,
            "time_budget_s": max(left, 1e-3),
            "seed": seed * 1009 + k,
            "clearance_m": clearance_m,
        }
        result, stats = _plan_step(task, step, world_poses, settings, scene)
        step_stats.append(stats)
        if isinstance(result, ObjectPlan):
            elapsed = time.perf_counter() - began
            return replace(
                result, paths=tuple(paths), planning_time_s=elapsed, stats=_plan_stats(paths, step_stats)
            )
        _log_path(k + 1, len(steps), step, result)
        paths.append(result)
        world_poses[step.part] = step.target
    elapsed = time.perf_counter() - began
    message = f"{len(paths)} part paths in {elapsed:.2f} s ({planner})"
    stats = _plan_stats(paths, step_stats)
    return ObjectPlan(True, message, ErrorCode.SUCCESS, tuple(paths), planning_time_s=elapsed, stats=stats)
