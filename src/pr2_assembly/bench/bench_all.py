"""``bench all``: every world x seeds through the whole pipeline (in process), plus comparisons.

Main table: verified ordering + RRTConnect, every world x ``seeds``. Comparisons on the first
``compare_seeds`` seeds: heuristic ordering, and two other OMPL planners. The runs go through
:func:`sweep.run_sweep` (``workers`` local processes, default one a core, or a Dask
``scheduler``); each run owns its task, planners and simulator and its output folder
``<out>/<world>/<method>_<planner>/seed_<k>/plan.json``. Every run's summary, with its CPU
time and its plan's SHA-256, is saved to ``bench/data/<data>.json`` (:mod:`bench_data`) and, in
OMPL's benchmark format, to ``bench/data/<data>.db`` (:mod:`ompl_db`), from which the table is
drawn (``<data>`` is ``all``, or ``all-<worlds>`` for some worlds).
"""

from __future__ import annotations

import hashlib
import math
import os
import platform
import re
import statistics
import time
from collections import Counter
from pathlib import Path

from pr2_assembly.bench import bench_data, ompl_db, sweep
from pr2_assembly.model import PACKAGE_ROOT

MAIN = ("verified", "RRTConnect")
STAGES = ("task", "base", "object", "arm", "sim")
COMPARISONS = (("heuristic", "RRTConnect"), ("verified", "RRT"), ("verified", "BKPIECE1"))
OUT_DIR = PACKAGE_ROOT / "out" / "bench"


def run_one(job: tuple) -> dict:
    """One pipeline run: (task folder or :class:`sweep.TaskBundle`, seed, method, planner) ->
    summary dict, with the plan itself under ``"plan"`` (the caller writes it)."""
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble, plan_dict

    folder, seed, method, planner = job
    if isinstance(folder, sweep.TaskBundle):  # shipped with the job to another machine
        folder = sweep.unpack(folder)
    began = time.process_time()  # this worker's CPU time: wall times swell when the cores are shared
    task = load_task(folder)
    report = assemble(
        task,
        Settings(seed=seed, method=method, planner=planner),
        InProcessBackend(task),
        progress=lambda _message: None,
    )
    errors = [r["position_error_m"] for r in report.final] or [float("nan")]
    angles = [r["orientation_error_rad"] for r in report.final] or [float("nan")]
    stats = report.object_plan.stats if report.object_plan is not None else {}
    return {
        "world": task.name,
        "seed": seed,
        "method": method,
        "planner": planner,
        "success": report.success,
        "message": report.message,
        "error_code": int(report.error_code),
        "retries": report.retries,
        "max_err_m": max(errors),
        "max_err_rad": max(angles),
        "base_moves": len(report.base.get("moves", [])),
        "min_clearance_m": report.base.get("sim_min_clearance_m") or float("nan"),
        "length_m": stats.get("length_m", float("nan")),
        "checks": stats.get("validity_checks", 0),
        "cpu_s": round(time.process_time() - began, 3),
        "host": f"{platform.node()}:{os.getpid()}",
        **{f"{k}_s": v for k, v in report.timings_s.items()},
        "plan": plan_dict(report),
    }


def save_plan(run: dict, out_dir: Path) -> dict:
    """Write the run's plan to its own folder; the run without the plan, with its SHA-256."""
    from pr2_assembly.pipeline import write_json_atomic

    run = dict(run)
    folder = Path(out_dir) / run["world"] / f"{run['method']}_{run['planner']}" / f"seed_{run['seed']}"
    path = write_json_atomic(folder / "plan.json", run.pop("plan"))
    run["plan_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    return run


def _describe(job: tuple) -> str:
    folder, seed, method, planner = job
    return f"{sweep.folder_name(folder)} seed {seed} {method}/{planner}"


def _summarise(runs: list[dict], world: str, method: str, planner: str) -> dict:
    mine = [r for r in runs if (r["world"], r["method"], r["planner"]) == (world, method, planner)]
    ok = [r for r in mine if r["success"]]
    total = [sum(r[f"{k}_s"] for k in STAGES) for r in mine]
    row = {
        "world": world,
        "method": method,
        "planner": planner,
        "success": f"{len(ok)}/{len(mine)}",
        "median_total_s": round(statistics.median(total), 2) if total else float("nan"),
        "median_cpu_s": round(statistics.median(r.get("cpu_s", math.nan) for r in mine), 2)
        if mine
        else math.nan,
    }
    for stage in STAGES:
        row[f"median_{stage}_s"] = round(statistics.median(r[f"{stage}_s"] for r in mine), 3) if mine else 0
    row["retries"] = sum(r["retries"] for r in mine)
    row["base_moves"] = max((r["base_moves"] for r in mine), default=0)
    row["min_clearance_mm"] = round(1000 * min((r["min_clearance_m"] for r in ok), default=float("nan")), 1)
    row["max_err_mm"] = round(1000 * max((r["max_err_m"] for r in ok), default=float("nan")), 2)
    row["max_err_deg"] = round(57.2958 * max((r["max_err_rad"] for r in ok), default=float("nan")), 2)
    # without the attempt's seed, so that the same failure on other seeds counts as one
    fails = Counter(re.sub(r" \(seed \d+\)", "", r["message"])[:80] for r in mine if not r["success"])
    row["commonest_failure"] = "; ".join(f"{n}x {m}" for m, n in fails.most_common(1))[:200]
    return row


def _jobs(worlds: list[Path], seeds, compare_seeds: int, ship: bool) -> list[tuple]:
    """The sweep's runs; ``ship``: each carries its task folder's files (a cluster's workers)."""
    task = {w: sweep.bundle(w) if ship else str(w) for w in worlds}
    jobs = [(task[w], s, *MAIN) for w in worlds for s in seeds]
    compared = list(seeds)[:compare_seeds]
    return jobs + [(task[w], s, m, p) for w in worlds for s in compared for m, p in COMPARISONS]


def _to_database(runs: list[dict], data: str, out_dir: Path, options: sweep.Options) -> Path:
    """OMPL logs of the runs (in ``out_dir/ompl_logs``) converted into ``<data_dir>/<data>.db``."""
    setup = {"sweep": data, "command": options.command, "machine": options.machine}
    setup["time_limit_s"] = 0.0  # no budget for a whole run: each stage has its own
    logs = ompl_db.write_logs(runs, Path(out_dir) / "ompl_logs", setup)
    return ompl_db.build_database(logs, Path(options.data_dir) / f"{data}.db")


def run(
    worlds_dir: Path,
    seeds=range(20),
    compare_seeds: int = 5,
    prefix: str = "",
    label="all",
    names=None,
    options: sweep.Options | None = None,
) -> tuple[list[dict], str]:
    """Rows (one per world x method x planner) and the last line
    ``<label>: worlds=<n> success=<k>/<m> median_total_s=<t>`` (main configuration only).

    ``prefix`` keeps the worlds whose folder name starts with it (``kit_``: the furniture kit);
    ``names``: only these worlds (default: every folder of ``worlds_dir``), saved to
    ``bench/data/<label>-<world>-....json`` (and ``.db``) instead of ``<label>.json``.
    ``options``: workers or scheduler, output and data folders (:class:`sweep.Options`).
    """
    options = options or sweep.Options()
    worlds = sorted(
        p for p in Path(worlds_dir).iterdir() if (p / "task.yaml").is_file() and p.name.startswith(prefix)
    )
    worlds = [w for w in worlds if names is None or w.name in names]
    jobs = _jobs(worlds, seeds, compare_seeds, ship=bool(options.scheduler))
    runs = sweep.run_sweep(run_one, jobs, **options.engine(), desc=f"bench {label}", describe=_describe)
    # a run on some worlds keeps its own file: the every-world runs behind the plots stay
    data = label if names is None else "-".join([label, *(w.name for w in worlds)])
    out_dir = options.out_dir or OUT_DIR / data
    runs = [save_plan(r, out_dir) for r in runs]
    saved = {"seeds": len(list(seeds)), "compare_seeds": compare_seeds, "runs": runs}
    bench_data.save(data, saved, options.data_dir)
    runs = ompl_db.load_runs(_to_database(runs, data, out_dir, options))  # the table comes from the db
    configs = [MAIN, *COMPARISONS] if compare_seeds else [MAIN]
    rows = [_summarise(runs, w.name, m, p) for m, p in configs for w in worlds]
    main = [r for r in runs if (r["method"], r["planner"]) == MAIN]
    ok = sum(r["success"] for r in main)
    median = statistics.median(ompl_db.total_s(r) for r in main)
    cpu = statistics.median(r["cpu_s"] for r in main)
    line = f"{label}: worlds={len(worlds)} success={ok}/{len(main)} median_total_s={median:.1f}"
    line += f" median_cpu_s={cpu:.1f}"
    return rows, line
