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
from pathlib import Path

from pr2_assembly import object_planning, scenes, task_planning
from pr2_assembly.bench import msl_reference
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


def run_problem(folder: Path, seeds: Sequence[int], budget: float) -> dict:
    """One problem folder, every seed, both planners; returns the result row."""
    task = load_task(folder)
    steps = task_planning.plan(task).steps
    project, reference = [], []
    for seed in seeds:
        reference.append(msl_reference.plan(task, task.step_m, time_budget_s=budget, seed=seed))
        project.append(_project(task, steps, budget, seed))
        _LOG.info("%s seed %d: project %s, reference %s", task.name, seed, project[-1], reference[-1])
    return _row(task.name, budget, project, reference)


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


def run(
    seeds: Sequence[int] = range(10),
    time_budget_s: float = 10.0,
    problems: Sequence[str] = tuple(scenes.MSL_PROBLEMS),
) -> tuple[list[dict], str]:
    """Every problem x seed; returns (rows, summary line)."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_msl_") as root:
        for name in problems:
            rows.append(run_problem(scenes.write_msl_problem(name, Path(root)), seeds, time_budget_s))
            _LOG.info("%s", rows[-1])
    return rows, summary_line(rows)
