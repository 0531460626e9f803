"""``bench all``: every world x seeds through the whole pipeline (in process), plus comparisons.

Main table: verified ordering + RRTConnect, every world x ``seeds``. Comparisons on the first
``compare_seeds`` seeds: heuristic ordering, and two other OMPL planners. Runs use two worker
processes (this machine has two cores); each run owns its task, planners and simulator. Every
run's summary, with its CPU time, is saved to ``bench/data/all.json`` (some worlds:
``all-<worlds>.json``; :mod:`bench_data`); a progress bar on stderr names the world and seed of
the run that finished last.
"""

from __future__ import annotations

import math
import re
import statistics
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from pr2_assembly.bench import bench_data

MAIN = ("verified", "RRTConnect")
STAGES = ("task", "base", "object", "arm", "sim")
COMPARISONS = (("heuristic", "RRTConnect"), ("verified", "RRT"), ("verified", "BKPIECE1"))


def run_one(job: tuple[str, int, str, str]) -> dict:
    """One pipeline run: (task folder, seed, method, planner) -> summary dict."""
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble

    folder, seed, method, planner = job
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
    return {
        "world": task.name,
        "seed": seed,
        "method": method,
        "planner": planner,
        "success": report.success,
        "message": report.message,
        "retries": report.retries,
        "max_err_m": max(errors),
        "max_err_rad": max(angles),
        "base_moves": len(report.base.get("moves", [])),
        "min_clearance_m": report.base.get("sim_min_clearance_m") or float("nan"),
        "cpu_s": round(time.process_time() - began, 3),
        **{f"{k}_s": v for k, v in report.timings_s.items()},
    }


def _run_jobs(jobs: list, workers: int) -> list[dict]:
    """Run the jobs on ``workers`` processes with a progress bar; results in job order."""
    results: list = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_one, job): k for k, job in enumerate(jobs)}
        with tqdm(total=len(jobs), desc="bench all", unit="run", file=sys.stderr) as bar:
            for future in as_completed(futures):
                k = futures[future]
                results[k] = future.result()
                world, seed, method, planner = jobs[k]
                bar.set_postfix_str(f"{Path(world).name} seed {seed} {method}/{planner}")
                bar.update()
    return results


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


def run(
    worlds_dir: Path,
    seeds=range(20),
    compare_seeds: int = 5,
    workers: int = 2,
    prefix: str = "",
    label="all",
    names=None,
) -> tuple[list[dict], str]:
    """Rows (one per world x method x planner) and the last line
    ``<label>: worlds=<n> success=<k>/<m> median_total_s=<t>`` (main configuration only).

    ``prefix`` keeps the worlds whose folder name starts with it (``kit_``: the furniture kit);
    ``names``: only these worlds (default: every folder of ``worlds_dir``), saved to
    ``bench/data/<label>-<world>-....json`` instead of ``<label>.json``.
    """
    worlds = sorted(
        p for p in Path(worlds_dir).iterdir() if (p / "task.yaml").is_file() and p.name.startswith(prefix)
    )
    worlds = [w for w in worlds if names is None or w.name in names]
    jobs = [(str(w), s, *MAIN) for w in worlds for s in seeds]
    jobs += [(str(w), s, m, p) for w in worlds for s in list(seeds)[:compare_seeds] for m, p in COMPARISONS]
    runs = _run_jobs(jobs, workers)
    # a run on some worlds keeps its own file: the every-world runs behind the plots stay
    data = label if names is None else "-".join([label, *(w.name for w in worlds)])
    bench_data.save(data, {"seeds": len(list(seeds)), "compare_seeds": compare_seeds, "runs": runs})
    configs = [MAIN, *COMPARISONS] if compare_seeds else [MAIN]
    rows = [_summarise(runs, w.name, m, p) for m, p in configs for w in worlds]
    main = [r for r in runs if (r["method"], r["planner"]) == MAIN]
    ok = sum(r["success"] for r in main)
    totals = [sum(r[f"{k}_s"] for k in STAGES) for r in main]
    median = statistics.median(totals)
    cpu = statistics.median(r["cpu_s"] for r in main)
    line = f"{label}: worlds={len(worlds)} success={ok}/{len(main)} median_total_s={median:.1f}"
    line += f" median_cpu_s={cpu:.1f}"
    return rows, line
