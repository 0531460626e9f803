"""``bench msl``: the project's object planner beside plain OMPL on MSL-format problems, in one process.

The problems (``pr2_assembly.scenes.msl_problems``) are written as MSL folders with every
parameter file MSL's folders hold, and loaded back through
:func:`pr2_assembly.model.task.load_task`, as a user's would be. Per problem and seed:

* project: the whole :func:`pr2_assembly.object_planning.plan` call (free-flying task plan
  computed once, outside the timing): search with the adaptive margin, smoothing, re-check,
  densification and the path's least clearance; its OMPL search and smoothing times apart;
* reference (:mod:`pr2_assembly.bench.msl_reference`): plain OMPL SE(3) RRTConnect with a
  python-fcl mesh-vs-mesh callback, the same bounds, metric, check resolution and seed.

Both get the same time budget and run alternately, so machine load hits both alike. A failure
is counted as a failure: the times are medians over the successful runs only. ``ratio`` is the
problem's median project time over its median reference time, ``search_ratio`` the same for the
project's search alone; a problem one side never solves has no ratio. ``median_ratio`` and
``search_ratio`` in the summary are the medians over the problems that have one.
"""

from __future__ import annotations

import logging
import math
import statistics
import tempfile
import time
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

from pr2_assembly import object_planning, scenes, task_planning
from pr2_assembly.bench import msl_reference, ompl_db, sweep
from pr2_assembly.model import load_task

_LOG = logging.getLogger(__name__)


def _project(task, steps, budget: float, seed: int) -> dict:
    began = time.perf_counter()
    plan = object_planning.plan(task, steps, time_budget_s=budget, seed=seed)
    wall = time.perf_counter() - began
    stats = plan.stats or {}
    return {
        "ok": plan.success,
        "s": wall,
        "search_s": stats.get("search_time_s", math.nan),
        "smooth_s": stats.get("smooth_time_s", math.nan),
        "clearance": stats.get("least_clearance", math.nan),
        "margin": min((p["margin"] for p in stats.get("parts", [])), default=math.nan),
        "over_budget": wall > budget * 1.05,
        "message": "" if plan.success else plan.message,
    }


def _median(values) -> float:
    values = [v for v in values if not math.isnan(v)]
    return statistics.median(values) if values else math.nan


def _row(name: str, budget: float, project: list[dict], reference: list) -> dict:
    won = [r for r in project if r["ok"]]
    project_s = _median([r["s"] for r in won])
    search_s = _median([r["search_s"] for r in won])
    reference_s = _median([t for ok, t in reference if ok])
    return {
        "problem": name,
        "runs": len(project),
        "project_success": len(won),
        "reference_success": sum(ok for ok, _ in reference),
        "project_median_s": project_s,
        "project_search_s": search_s,
        "project_smooth_s": _median([r["smooth_s"] for r in won]),
        "reference_median_s": reference_s,
        "ratio": project_s / reference_s,
        "search_ratio": search_s / reference_s,
        "project_max_s": max(r["s"] for r in project),
        "over_budget": sum(r["over_budget"] for r in project),
        "budget_s": budget,
        "least_clearance": min((r["clearance"] for r in won), default=math.nan),
        "margins": " ".join(f"{m:g}" for m in sorted({r["margin"] for r in won})),
        "failure": statistics.mode([r["message"] for r in project if not r["ok"]] or [""])[:80],
    }


@lru_cache(maxsize=8)
def _problem(folder: str):
    """A problem's task and free-flying task plan, once per worker process (outside the timing)."""
    task = load_task(folder)
    return task, task_planning.plan(task).steps


def run_seed(job: tuple) -> tuple[dict, tuple[bool, float]]:
    """(problem folder or bundle, seed, budget s) -> (project run (:func:`_project`), reference (ok, s))."""
    folder, seed, budget = job
    if isinstance(folder, sweep.TaskBundle):
        folder = sweep.unpack(folder)
    task, steps = _problem(str(folder))
    reference = msl_reference.plan(task, task.step_m, time_budget_s=budget, seed=seed)
    project = _project(task, steps, budget, seed)
    _LOG.info("%s seed %d: project %s, reference %s", task.name, seed, project, reference)
    return project, reference


def run_problem(folder: Path, seeds: Sequence[int], budget: float) -> dict:
    """One problem folder, every seed, both planners; returns the result row."""
    results = [run_seed((folder, seed, budget)) for seed in seeds]
    return _row(_problem(str(folder))[0].name, budget, [p for p, _ in results], [r for _, r in results])


def summary_line(rows: Sequence[dict]) -> str:
    """``msl: problems=<n> project_success=<k>/<m> reference_success=<k>/<m> median_ratio=<r>
    search_ratio=<q>`` (one line)."""
    runs = sum(r["runs"] for r in rows)
    project = sum(r["project_success"] for r in rows)
    reference = sum(r["reference_success"] for r in rows)
    return (
        f"msl: problems={len(rows)} project_success={project}/{runs} "
        f"reference_success={reference}/{runs} median_ratio={_median([r['ratio'] for r in rows]):.2f} "
        f"search_ratio={_median([r['search_ratio'] for r in rows]):.2f}"
    )


OMPL_PROPERTIES = ompl_db.properties(
    "time_s",
    ("search_time", "REAL", "search_s"),
    ("smooth_time", "REAL", "smooth_s"),
    ("least_clearance", "REAL", "clearance"),
    ("margin", "REAL", "margin"),
    ("over_budget", "BOOLEAN", "over_budget"),
    ("message", "VARCHAR(512)", "message"),
)


def _raw(name: str, seeds: Sequence[int], results: list) -> list[dict]:
    """The runs of one problem as OMPL benchmark runs: planner ``project`` or ``reference``."""
    runs = []
    for seed, (mine, (ref_ok, ref_seconds)) in zip(seeds, results):
        runs.append({"world": name, "planner": "project", "seed": seed, "success": mine["ok"], **mine})
        runs[-1].update(time_s=mine["s"])
        runs.append({"world": name, "planner": "reference", "seed": seed, "success": ref_ok})
        runs[-1].update(time_s=ref_seconds, search_s=ref_seconds, smooth_s=None)
    return runs


def _problem_row(name: str, budget: float, runs: list[dict]) -> dict:
    """:func:`_row` of one problem from its runs in ``msl.db`` (:func:`ompl_db.load_runs`)."""
    mine = sorted((r for r in runs if r["world"] == name), key=lambda r: r["seed"])
    project = [r | {"ok": r["success"], "s": r["time_s"]} for r in mine if r["planner"] == "project"]
    reference = [(r["success"], r["time_s"]) for r in mine if r["planner"] == "reference"]
    return _row(name, budget, project, reference)


def run(
    seeds: Sequence[int] = range(10),
    time_budget_s: float = 10.0,
    problems: Sequence[str] = tuple(scenes.MSL_PROBLEMS),
    options: sweep.Options | None = None,
) -> tuple[list[dict], str]:
    """Every problem x seed (one sweep job each: ``options``); returns (rows, summary line).
    The runs also go to ``bench/data/msl.db`` (OMPL's benchmark database)."""
    options = options or sweep.Options(workers=1)
    raw, names = [], []
    with tempfile.TemporaryDirectory(prefix="bench_msl_") as root:
        folders = [scenes.write_msl_problem(name, Path(root)) for name in problems]
        where = {f: sweep.bundle(f) if options.scheduler else str(f) for f in folders}
        jobs = [(where[f], seed, time_budget_s) for f in folders for seed in seeds]
        describe = lambda job: f"{sweep.folder_name(job[0])} seed {job[1]}"  # noqa: E731
        results = sweep.run_sweep(run_seed, jobs, **options.engine(), desc="bench msl", describe=describe)
        for k, folder in enumerate(folders):
            names.append(_problem(str(folder))[0].name)
            raw += _raw(names[-1], seeds, results[k * len(seeds) : (k + 1) * len(seeds)])
    description = "free-flying MSL problem, whole object plan"
    database = ompl_db.to_database(
        raw,
        options.named("msl"),
        options,
        OMPL_PROPERTIES,
        description=description,
        time_limit_s=time_budget_s,
    )
    runs = ompl_db.load_runs(database, OMPL_PROPERTIES)  # the table comes from the database
    rows = [_problem_row(name, time_budget_s, runs) for name in names]
    for row in rows:
        _LOG.info("%s", row)
    return rows, summary_line(rows)
