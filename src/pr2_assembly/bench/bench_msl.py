"""``bench msl``: the project's object planner beside plain OMPL on MSL-format problems.

The problems (``pr2_assembly.scenes.msl_problems``) are written as MSL folders and loaded back
through :func:`pr2_assembly.model.task.load_task`, as a user's would be. Per problem and seed:

* project: the whole :func:`pr2_assembly.object_planning.plan` call (free-flying task plan computed once,
  outside the timing): search, simplification, re-checks and densification;
* reference (:mod:`pr2_assembly.bench.msl_reference`): plain OMPL SE(3) RRTConnect with a
  python-fcl mesh-vs-mesh callback, the same bounds, the same check step, the same seed.

Both get the same time budget; they run alternately, so machine load hits both alike. A run
that fails costs its wall time (about the budget). ``ratio`` is the problem's median project
time over its median reference time; ``median_ratio`` is the median of the problems' ratios.
"""

from __future__ import annotations

import logging
import statistics
import tempfile
import time
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

from pr2_assembly import object_planning, scenes, task_planning
from pr2_assembly.bench import msl_reference, ompl_db, sweep
from pr2_assembly.model import PACKAGE_ROOT, load_task

_LOG = logging.getLogger(__name__)


def _project(task, steps, budget: float, seed: int) -> tuple[bool, float, int]:
    began = time.perf_counter()
    plan = object_planning.plan(task, steps, time_budget_s=budget, seed=seed)
    poses = sum(len(p.poses) for p in plan.paths)
    return plan.success, time.perf_counter() - began, poses


def _row(name: str, project: list, reference: list) -> dict:
    project_s = statistics.median(t for _, t, _ in project)
    reference_s = statistics.median(t for _, t in reference)
    return {
        "problem": name,
        "runs": len(project),
        "project_success": sum(ok for ok, _, _ in project),
        "reference_success": sum(ok for ok, _ in reference),
        "project_median_s": project_s,
        "reference_median_s": reference_s,
        "ratio": project_s / reference_s,
        "project_max_s": max(t for _, t, _ in project),
        "reference_max_s": max(t for _, t in reference),
        "path_poses": statistics.median([n for ok, _, n in project if ok] or [0]),
    }


@lru_cache(maxsize=8)
def _problem(folder: str):
    """A problem's task and free-flying task plan, once per worker process (outside the timing)."""
    task = load_task(folder)
    return task, task_planning.plan(task).steps


def run_seed(job: tuple) -> tuple[tuple[bool, float, int], tuple[bool, float]]:
    """(problem folder or bundle, seed, budget s) -> (project (ok, s, poses), reference (ok, s))."""
    folder, seed, budget = job
    if isinstance(folder, sweep.TaskBundle):
        folder = sweep.unpack(folder)
    task, steps = _problem(str(folder))
    reference = msl_reference.plan(task, task.step_m, time_budget_s=budget, seed=seed)
    project = _project(task, steps, budget, seed)
    _LOG.info("%s seed %d: project %s, reference %s", task.name, seed, project[:2], reference)
    return project, reference


def run_problem(folder: Path, seeds: Sequence[int], budget: float) -> dict:
    """One problem folder, every seed, both planners; returns the result row."""
    results = [run_seed((folder, seed, budget)) for seed in seeds]
    return _row(_problem(str(folder))[0].name, [p for p, _ in results], [r for _, r in results])


def summary_line(rows: Sequence[dict]) -> str:
    """``msl: problems=<n> project_success=<k>/<m> reference_success=<k>/<m> median_ratio=<r>``."""
    runs = sum(r["runs"] for r in rows)
    project = sum(r["project_success"] for r in rows)
    reference = sum(r["reference_success"] for r in rows)
    ratio = statistics.median(r["ratio"] for r in rows) if rows else float("nan")
    return (
        f"msl: problems={len(rows)} project_success={project}/{runs} "
        f"reference_success={reference}/{runs} median_ratio={ratio:.2f}"
    )


OMPL_PROPERTIES = (
    ("time", "REAL", "time_s"),
    ("solved", "BOOLEAN", "success"),
    ("seed", "INTEGER", "seed"),
    ("path_poses", "INTEGER", "path_poses"),
)


def _raw(name: str, seeds: Sequence[int], results: list) -> list[dict]:
    """The runs of one problem as OMPL benchmark runs: planner ``project`` or ``reference``."""
    runs = []
    for seed, ((ok, seconds, poses), (ref_ok, ref_seconds)) in zip(seeds, results):
        runs.append({"world": name, "planner": "project", "seed": seed, "success": ok, "time_s": seconds})
        runs[-1]["path_poses"] = poses
        runs.append({"world": name, "planner": "reference", "seed": seed, "success": ref_ok})
        runs[-1].update(time_s=ref_seconds, path_poses=None)
    return runs


def run(
    seeds: Sequence[int] = range(10),
    time_budget_s: float = 10.0,
    problems: Sequence[str] = tuple(scenes.MSL_PROBLEMS),
    options: sweep.Options | None = None,
) -> tuple[list[dict], str]:
    """Every problem x seed (one sweep job each: ``options``); returns (rows, summary line).
    The runs also go to ``bench/data/msl.db`` (OMPL's benchmark database)."""
    options = options or sweep.Options(workers=1)
    rows, raw = [], []
    with tempfile.TemporaryDirectory(prefix="bench_msl_") as root:
        folders = [scenes.write_msl_problem(name, Path(root)) for name in problems]
        where = {f: sweep.bundle(f) if options.scheduler else str(f) for f in folders}
        jobs = [(where[f], seed, time_budget_s) for f in folders for seed in seeds]
        describe = lambda job: f"{sweep.folder_name(job[0])} seed {job[1]}"  # noqa: E731
        results = sweep.run_sweep(run_seed, jobs, **options.engine(), desc="bench msl", describe=describe)
        for k, folder in enumerate(folders):
            mine = results[k * len(seeds) : (k + 1) * len(seeds)]
            name = _problem(str(folder))[0].name
            rows.append(_row(name, [p for p, _ in mine], [r for _, r in mine]))
            raw += _raw(name, seeds, mine)
            _LOG.info("%s", rows[-1])
    setup = {"sweep": "msl", "command": options.command, "machine": options.machine}
    setup |= {"time_limit_s": time_budget_s, "description": "free-flying MSL problem, whole object plan"}
    out_dir = options.out_dir or PACKAGE_ROOT / "out" / "bench" / "msl"
    logs = ompl_db.write_logs(raw, Path(out_dir) / "ompl_logs", setup, OMPL_PROPERTIES)
    ompl_db.build_database(logs, Path(options.data_dir) / "msl.db")
    return rows, summary_line(rows)
