"""Object-planning benchmark: every world x planner x seed, one whole-world :func:`object_planner.plan`.

Per world and planner: successes over the seeds, median whole-world planning time, validity
checks per second through the OMPL callback (calls / wall time inside OMPL's solve and
simplify), and the median path-length ratio (sum of path lengths / sum of straight-line
distances). The task plan comes from :mod:`pr2_assembly.task_planning.task_planner` when it exists and
succeeds, else from :func:`simple_steps`; it is computed once per world, outside the timing.
Every plan's world, seed, part count, success and time go to ``bench/data/object.json``.
"""

from __future__ import annotations

import logging
import statistics
from collections import defaultdict
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np

from pr2_assembly import object_planning
from pr2_assembly.bench import bench_data, ompl_db, sweep
from pr2_assembly.model import ErrorCode, Task, load_task
from pr2_assembly.model.geometry import transform_points
from pr2_assembly.model.plan_types import STAGE_BUILD, STAGE_PREPARE, Step

_LOG = logging.getLogger(__name__)

DEFAULT_PLANNERS = ("RRTConnect", "RRT", "KPIECE1")
UP = np.array([0.0, 0.0, 1.0])
APPROACHES = tuple(
    np.array(v, dtype=float) for v in ((0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))
)
PARKING_GAP_M = 0.03


def _bottom_z(part, pose: np.ndarray) -> float:
    return float(np.min(transform_points(pose, np.asarray(part.mesh.vertices))[:, 2]))


def _parking_poses(task: Task, parts) -> dict[str, np.ndarray]:
    """Poses in the parking lot on a row-major grid, initial orientation, resting on ``lot.z``."""
    lot, poses = task.parking_lot, {}
    x, y, row_depth = lot.lower[0], lot.lower[1], 0.0
    for part in parts:
        extents = np.ptp(transform_points(part.initial, np.asarray(part.mesh.vertices)), axis=0)
        if y + extents[1] > lot.upper[1] + 1e-9:
            x, y, row_depth = x + row_depth + PARKING_GAP_M, lot.lower[1], 0.0
        pose = part.initial.copy()
        pose[:2, 3] += np.array([x + extents[0] / 2, y + extents[1] / 2]) - _footprint_centre(part)
        pose[2, 3] += lot.z - _bottom_z(part, part.initial)
        poses[part.name] = pose
        y, row_depth = y + extents[1] + PARKING_GAP_M, max(row_depth, extents[0])
    return poses


def _footprint_centre(part) -> np.ndarray:
    points = transform_points(part.initial, np.asarray(part.mesh.vertices))[:, :2]
    return (points.min(axis=0) + points.max(axis=0)) / 2


def _approach(task: Task, part, current: dict, scene) -> np.ndarray:
    for approach in APPROACHES:
        if object_planning.approach_clear(task, part.name, part.goal, approach, current, scene):
            return approach
    return APPROACHES[0]


def simple_steps(task: Task) -> list[Step]:
    """A fallback task plan: park graspable parts if there is a lot, then build bottom-up.

    With a parking lot every graspable part is parked first (highest first) and then every
    parked or misplaced part is built in order of its goal's lowest point; without one only
    the misplaced parts are built. Depart is ``+z``; the approach is the first of ``-z, +x,
    -x, +y, -y`` along which the part can back out of its goal among the parts at their
    current poses (placed ones at their goals).
    """
    scene = object_planning.Scene(task)
    current = {p.name: p.initial for p in task.parts}
    steps, movers = [], [p for p in task.parts if p.needs_move]
    if task.parking_lot is not None:
        graspable = sorted((p for p in task.parts if p.grasps), key=lambda p: -_bottom_z(p, p.initial))
        parking = _parking_poses(task, graspable)
        for part in graspable:
            target = parking[part.name]
            steps.append(Step(part.name, STAGE_PREPARE, current[part.name], target, UP, -UP, "parking"))
            current[part.name] = target
        movers = sorted({p.name: p for p in movers + graspable}.values(), key=lambda p: p.name)
    for part in sorted(movers, key=lambda p: (round(_bottom_z(p, p.goal), 4), p.name)):
        approach = _approach(task, part, current, scene)
        steps.append(Step(part.name, STAGE_BUILD, current[part.name], part.goal, UP, approach, "bottom-up"))
        current[part.name] = part.goal
    return steps


def task_steps(task: Task) -> tuple[list[Step], str]:
    """The task planner's steps when it is available and succeeds, else :func:`simple_steps`."""
    try:
        from pr2_assembly import task_planning

        result = task_planning.plan(task)
        if result.success and result.steps:
            return list(result.steps), "task_planner"
        _LOG.warning("%s: task planner failed (%s); using the fallback order", task.name, result.message)
    except Exception as exc:  # the task planner is another module's work; the bench must still run
        _LOG.warning("%s: task planner unavailable (%s); using the fallback order", task.name, exc)
    return simple_steps(task), "fallback"


def _row(world: str, planner: str, plans: list[dict]) -> dict:
    """A table row from the world's plans with ``planner`` as :func:`_raw` gives them (or as
    ``object.db`` gives them back: :func:`ompl_db.load_runs`)."""
    ok = [p for p in plans if p["success"]]
    checks = sum(p["checks"] for p in plans)
    ompl_s = sum(ompl_db.number(p["ompl_time_s"]) for p in plans)
    parts = sum(p["planned_parts"] for p in ok)
    return {
        "world": world,
        "planner": planner,
        "runs": len(plans),
        "success": len(ok),
        "median_s": statistics.median(p["planning_time_s"] for p in plans),
        "max_s": max(p["planning_time_s"] for p in plans),
        "checks": checks,
        "ompl_s": ompl_s,
        "checks_per_s": checks / ompl_s if ompl_s > 0 else 0.0,
        "length_ratio": statistics.median(p["length_ratio"] for p in ok) if ok else float("nan"),
        "extra_rotation_deg": statistics.median(p["extra_rotation_deg"] for p in ok) if ok else float("nan"),
        "failures": sorted(
            {f"{p['failed_part']}: {ErrorCode(p['error_code']).name}" for p in plans if not p["success"]}
        ),
        # the share of the planned part paths that passed the arm planner's checks (robot-aware)
        "arm_verified": sum(p["verified_parts"] for p in ok) / parts if parts else float("nan"),
    }


def _extra_rotation_deg(plan) -> float:
    """Total rotation beyond the straight-line bound, summed over the parts (deg)."""
    if not plan.success:
        return float("nan")
    extra = plan.stats["rotation_rad"] - plan.stats["straight_rotation_rad"]
    return float(np.degrees(max(extra, 0.0)))  # never below the bound but for rounding


def summary_line(rows: Sequence[dict], planner: str = "RRTConnect") -> str:
    """``object: worlds=<n> success=<k>/<m> median_s=<t> checks_per_s=<r>`` for ``planner``.

    ``median_s`` is the slowest world's median whole-world time, so it meets a target only when
    every world does; ``checks_per_s`` pools all runs of the planner.
    """
    mine = [r for r in rows if r["planner"] == planner]
    checks, ompl_s = sum(r["checks"] for r in mine), sum(r["ompl_s"] for r in mine)
    success, runs = sum(r["success"] for r in mine), sum(r["runs"] for r in mine)
    return (
        f"object: worlds={len(mine)} success={success}/{runs} "
        f"median_s={max((r['median_s'] for r in mine), default=0.0):.3f} "
        f"checks_per_s={checks / ompl_s if ompl_s > 0 else 0.0:.0f}"
    )


# (database column, SQL type, key of a raw plan (:func:`_raw`))
OMPL_PROPERTIES = ompl_db.properties(
    "planning_time_s",
    ("parts", "INTEGER", "parts"),
    ("checks", "INTEGER", "checks"),
    ("ompl_time", "REAL", "ompl_time_s"),
    ("length", "REAL", "length_m"),
    ("length_ratio", "REAL", "length_ratio"),
    ("error_code", "INTEGER", "error_code"),
    ("failed_part", "VARCHAR(128)", "failed_part"),
    ("extra_rotation", "REAL", "extra_rotation_deg"),
    ("planned_parts", "INTEGER", "planned_parts"),
    ("verified_parts", "INTEGER", "verified_parts"),
)


@lru_cache(maxsize=8)
def _world(folder: str) -> tuple[Task, tuple[Step, ...]]:
    """A world's task and steps, once per worker process (outside the timing)."""
    task = load_task(folder)
    steps, source = task_steps(task)
    _LOG.info("%s: %d steps (%s)", task.name, len(steps), source)
    return task, tuple(steps)


def plan_world(job: tuple):
    """One whole-world plan: (task folder or bundle, planner, seed, budget s) -> ObjectPlan."""
    folder, planner, seed, budget = job
    if isinstance(folder, sweep.TaskBundle):
        folder = sweep.unpack(folder)
    task, steps = _world(str(folder))
    return object_planning.plan(task, list(steps), planner=planner, time_budget_s=budget, seed=seed)


def run(
    worlds_dir: Path,
    seeds: Sequence[int] = range(20),
    planners: Sequence[str] = DEFAULT_PLANNERS,
    time_budget_s: float = 5.0,
    options: sweep.Options | None = None,
) -> tuple[list[dict], str]:
    """Benchmark every world folder under ``worlds_dir``; returns (rows, summary line).

    The plans run through :func:`sweep.run_sweep` (``options``: workers or a Dask scheduler);
    times are wall-clock, so workers that share cores make them longer.
    """
    options = options or sweep.Options(workers=1)
    folders = sorted(p for p in Path(worlds_dir).iterdir() if (p / "task.yaml").is_file())
    where = {f: sweep.bundle(f) if options.scheduler else str(f) for f in folders}
    jobs = [(where[f], planner, s, time_budget_s) for f in folders for planner in planners for s in seeds]
    cost = expected_s(options.data_dir)
    plans = sweep.run_sweep(
        plan_world, jobs, **options.engine(), desc="bench object", describe=_describe, cost=cost
    )
    raw = []
    for k, folder in enumerate(folders):
        world, parts = load_task(folder).name, len(_world(str(folder))[1])
        for j, planner in enumerate(planners):
            mine = plans[(k * len(planners) + j) * len(seeds) :][: len(seeds)]
            raw += [_raw(world, planner, s, parts, plan) for s, plan in zip(seeds, mine)]
    bench_data.save(options.named("object"), {"time_budget_s": time_budget_s, "plans": raw}, options.data_dir)
    rows = _rows(ompl_db.load_runs(_to_database(raw, options, time_budget_s), OMPL_PROPERTIES))
    return rows, summary_line(rows)


def _rows(plans: list[dict]) -> list[dict]:
    """A row a (world, planner), in the order of the plans (as ``object.db`` holds them)."""
    groups = defaultdict(list)
    for plan in plans:
        groups[plan["world"], plan["planner"]].append(plan)
    rows = [_row(world, planner, mine) for (world, planner), mine in groups.items()]
    for row in rows:
        _LOG.info(format_row(row))
    return rows


def expected_s(data_dir: Path):
    """``cost(job)`` for :func:`sweep.run_sweep`: the median planning seconds of the job's world
    and planner in the saved ``object.json``, else its budget (the longest runs go first)."""
    saved = bench_data.load("object", data_dir) or {}
    times = defaultdict(list)
    for plan in saved.get("plans", []):
        times[plan["world"], plan["planner"]].append(plan["planning_time_s"])

    def cost(job: tuple) -> float:
        folder, planner, _seed, budget = job
        history = times.get((sweep.folder_name(folder), planner))
        return statistics.median(history) if history else budget

    return cost


def _describe(job: tuple) -> str:
    folder, planner, seed, _ = job
    return f"{sweep.folder_name(folder)} seed {seed} {planner}"


def _to_database(raw: list[dict], options: sweep.Options, budget: float) -> Path:
    """The plans as OMPL benchmark logs (``out/bench/object/ompl_logs``) -> ``object.db``."""
    description = "whole-world object planning (every part, in order)"
    return ompl_db.to_database(
        raw, options.named("object"), options, OMPL_PROPERTIES, description=description, time_limit_s=budget
    )


def _raw(world: str, planner: str, seed: int, parts: int, plan) -> dict:
    """One whole-world plan as saved in ``bench/data/object.json`` (and ``object.db``)."""
    paths = plan.stats.get("parts", []) if plan.success else []
    return {
        "world": world,
        "planner": planner,
        "seed": seed,
        "parts": parts,
        "success": plan.success,
        "planning_time_s": plan.planning_time_s,
        "checks": plan.stats.get("validity_checks", 0),
        "ompl_time_s": plan.stats.get("ompl_time_s", float("nan")),
        "length_m": plan.stats.get("length_m", float("nan")),
        "length_ratio": plan.stats.get("length_ratio", float("nan")),
        "error_code": int(plan.error_code),
        "failed_part": plan.failed_part or "",
        "extra_rotation_deg": _extra_rotation_deg(plan),
        "planned_parts": len(paths),
        "verified_parts": sum(bool(part.get("carrier")) for part in paths),
    }


def format_row(row: dict) -> str:
    """One human-readable line of a result row."""
    return (
        f"{row['world']:<15} {row['planner']:<10} {row['success']:>2}/{row['runs']:<2} "
        f"median {row['median_s']:.3f} s (max {row['max_s']:.3f})  {row['checks_per_s']:>7.0f} checks/s  "
        f"length x{row['length_ratio']:.2f}  extra rotation {row['extra_rotation_deg']:.1f} deg  "
        f"arm-verified {row['arm_verified']:.0%}"
        + (f"  failures: {'; '.join(row['failures'])}" if row["failures"] else "")
    )


def markdown_table(rows: Sequence[dict]) -> str:
    """The rows as a markdown table for ``bench/RESULTS.md``."""
    lines = [
        "| world | planner | success | median s | max s | checks/s | length ratio | extra rotation deg"
        " | arm-verified |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['world']} | {r['planner']} | {r['success']}/{r['runs']} | {r['median_s']:.3f} | "
            f"{r['max_s']:.3f} | {r['checks_per_s']:.0f} | {r['length_ratio']:.2f} | "
            f"{r['extra_rotation_deg']:.1f} | {r['arm_verified']:.0%} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """``bench_object [worlds_dir] [n_seeds] [planner ...]``: run and log the table and summary."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger(object_planning.__name__).setLevel(logging.WARNING)  # per-step lines
    worlds = Path(args[0]) if args else Path(__file__).resolve().parents[3] / "worlds"
    seeds = range(int(args[1])) if len(args) > 1 else range(20)
    planners = tuple(args[2:]) or DEFAULT_PLANNERS
    rows, line = run(worlds, seeds, planners)
    _LOG.info("\n%s", markdown_table(rows))
    _LOG.info(line)


if __name__ == "__main__":
    main()
