"""``bench all``: every world x seeds through the whole pipeline (in process), plus comparisons.

Main table: verified ordering + RRTConnect, every world x ``seeds``. Comparisons on the first
``compare_seeds`` seeds: heuristic ordering, and two other OMPL planners. The runs go through
:func:`sweep.run_sweep` (``workers`` local processes, default one a core, or a Dask
``scheduler``); each run owns its task, planners and simulator and its output folder
``<out>/<world>/<method>_<planner>/seed_<k>/plan.json``. Every run's summary, with its CPU
time and its plan's SHA-256, is saved to ``bench/data/<data>.json`` (:mod:`bench_data`) and, in
OMPL's benchmark format, to ``bench/data/<data>.db`` (:mod:`ompl_db`), from which the table is
drawn (``<data>`` is ``all``, or ``all-<worlds>`` for some worlds). The runs expected to take
longest start first (:func:`expected_s`); the last line compares the sweep's wall time with the
runs' own (:func:`sweep_line`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import re
import statistics
import time
from collections import Counter, defaultdict
from pathlib import Path

import yaml

from pr2_assembly.bench import bench_data, ompl_db, stopping, sweep
from pr2_assembly.model import PACKAGE_ROOT

MAIN = ("verified", "RRTConnect")
STAGES = ("task", "base", "object", "arm", "sim")
COMPARISONS = (("heuristic", "RRTConnect"), ("verified", "RRT"), ("verified", "BKPIECE1"))
OUT_DIR = PACKAGE_ROOT / "out" / "bench"
UNKNOWN_S_PER_PART = 5.0  # a world no saved sweep has run: ~5 s a part (bench/data/all*.json)


def run_one(job: tuple) -> dict:
    """One pipeline run: (task folder or :class:`sweep.TaskBundle`, seed, method, planner) ->
    summary dict, with the plan itself under ``"plan"`` (the caller writes it)."""
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble, plan_dict

    folder, seed, method, planner = job
    if isinstance(folder, sweep.TaskBundle):  # shipped with the job to another machine
        folder = sweep.unpack(folder)
    began = time.process_time()  # this worker's CPU time: wall times swell when the cores are shared
    started = time.perf_counter()
    task = load_task(folder)
    report = assemble(
        task,
        Settings(seed=seed, method=method, planner=planner),
        InProcessBackend(task),
        progress=stopping.stop_point,  # a Ctrl-C that Python dropped is raised at the next step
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
        "wall_s": round(time.perf_counter() - started, 3),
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


def expected_s(data_dir: Path):
    """``cost(job)`` for :func:`sweep.run_sweep`: a run's median total seconds in the sweeps
    saved in ``data_dir`` (``all*.json``, ``kit*.json``) for its world and configuration, else
    for its world, else :data:`UNKNOWN_S_PER_PART` a part of its task."""
    by_config, by_world = defaultdict(list), defaultdict(list)
    for path in sorted([*Path(data_dir).glob("all*.json"), *Path(data_dir).glob("kit*.json")]):
        for run in json.loads(path.read_text()).get("runs", []):
            by_config[run["world"], run["method"], run["planner"]].append(ompl_db.total_s(run))
            by_world[run["world"]].append(ompl_db.total_s(run))

    def cost(job: tuple) -> float:
        folder, _seed, method, planner = job
        world = sweep.folder_name(folder)
        history = by_config.get((world, method, planner)) or by_world.get(world)
        return statistics.median(history) if history else UNKNOWN_S_PER_PART * _parts(folder)

    return cost


def _parts(folder) -> int:
    """The parts of a job's task (a folder; a shipped bundle counts as one part)."""
    if isinstance(folder, sweep.TaskBundle):
        return 1
    return len((yaml.safe_load((Path(folder) / "task.yaml").read_text()) or {}).get("parts") or [])


def sweep_line(runs: list[dict], wall_s: float, options: sweep.Options, load: tuple) -> str:
    """``workers=<n> wall_s=<w> serial_equivalent_s=<s> ratio=<w/s> cpu_s=<c> cpu_ratio=<r>
    load=<before>-<after>``: ``serial_equivalent_s`` sums the runs' own wall times (what they
    took one after the other), ``cpu_ratio`` is the busiest worker's CPU seconds over all the
    runs' (the ratio of an idle machine with as many cores as workers, whatever the load);
    `` resumed=<k>`` when ``k`` runs came from a stopped sweep's partial log (``wall_s`` is this
    sweep's, which did not run them: its ratios are not a whole sweep's)."""
    serial = sum(ompl_db.number(r.get("wall_s")) for r in runs)
    cpu_by_worker = Counter()
    for r in runs:
        cpu_by_worker[r.get("host", "")] += ompl_db.number(r.get("cpu_s"))
    cpu = sum(cpu_by_worker.values())
    workers = "dask" if options.scheduler else options.workers or sweep.default_workers()
    reused = options.partial.reused_runs if options.partial is not None else 0
    return (
        f"workers={workers} wall_s={wall_s:.1f} serial_equivalent_s={serial:.1f} "
        f"ratio={wall_s / serial if serial else math.nan:.2f} cpu_s={cpu:.1f} "
        f"cpu_ratio={max(cpu_by_worker.values(), default=0.0) / cpu if cpu else math.nan:.2f} "
        f"load={load[0]:.1f}-{load[1]:.1f}" + (f" resumed={reused}" if reused else "")
    )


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
    ``<label>: worlds=<n> success=<k>/<m> median_total_s=<t> median_cpu_s=<c>`` (main
    configuration only) followed by the sweep's own figures (:func:`sweep_line`).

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
    began, load_before = time.perf_counter(), os.getloadavg()[0]
    runs = sweep.run_sweep(
        run_one,
        jobs,
        **options.engine(),
        desc=f"bench {label}",
        describe=_describe,
        cost=expected_s(options.data_dir),
    )
    wall_s, load = time.perf_counter() - began, (load_before, os.getloadavg()[0])
    # a run on some worlds keeps its own file: the every-world runs behind the plots stay
    data = options.named(label if names is None else "-".join([label, *(w.name for w in worlds)]))
    out_dir = options.out_dir or OUT_DIR / data
    runs = [save_plan(r, out_dir) for r in runs]
    saved = {"seeds": len(list(seeds)), "compare_seeds": compare_seeds, "runs": runs}
    bench_data.save(data, saved, options.data_dir)
    # no budget for a whole run (each stage has its own); the table comes from the database
    runs = ompl_db.load_runs(ompl_db.to_database(runs, data, options, out_dir=out_dir))
    configs = [MAIN, *COMPARISONS] if compare_seeds else [MAIN]
    rows = [_summarise(runs, w.name, m, p) for m, p in configs for w in worlds]
    main = [r for r in runs if (r["method"], r["planner"]) == MAIN]
    ok = sum(r["success"] for r in main)
    median = statistics.median(ompl_db.total_s(r) for r in main)
    cpu = statistics.median(r["cpu_s"] for r in main)
    line = f"{label}: worlds={len(worlds)} success={ok}/{len(main)} median_total_s={median:.1f}"
    line += f" median_cpu_s={cpu:.1f} {sweep_line(runs, wall_s, options, load)}"
    return rows, line
