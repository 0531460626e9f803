"""``bench recover``: inject each fault kind at a random step and count detections and recoveries.

For every fixed-base world (the kit's included) x seed x fault kind (:data:`KINDS`), one
in-process run with one fault
(``slip@k``, ``drop@k``, ``push@k``, ``offset@k:20``; ``k`` drawn from the world's steps with
the seed, a push from the second step on) and one attempt, so a recovery is not confused with a
retry from the start. A fault is *harmless* when it was applied but nothing deviated (no event,
every part within tolerance: e.g. a leg pushed back into its socket by the contacts); the
others count: *detected* when monitoring reported an event, *recovered* when the run then
ended with every part within tolerance. Runs are one after another in this process, or on
``--workers`` processes (:mod:`.sweep`). Raw runs go to ``bench/data/recover*.json`` and,
as OMPL benchmark logs (an experiment a world, a configuration a fault kind), into
``bench/data/recover*.db``.
Last line: ``recover: faults=N detected=D recovered=K rate=K/N median_replan_s=S``; a bar plot
a fault kind in ``bench/plots/recover*.png``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

from pr2_assembly.bench import bench_data, bench_plots, ompl_db, stopping, sweep

KINDS = ("slip", "drop", "push", "offset")
OFFSET_MM = 20


def fault_spec(kind: str, steps: int, seed: int) -> str:
    """The ``--inject`` text of a fault of ``kind`` at a step drawn with ``seed`` (1-based)."""
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    first = 2 if kind == "push" else 1  # a push needs a part placed before
    step = int(rng.integers(first, steps + 1)) if steps >= first else first
    return f"{kind}@{step}" + (f":{OFFSET_MM}" if kind == "offset" else "")


def run_one(folder: Path, seed: int, kind: str) -> dict:
    """One run with one fault of ``kind``; its summary."""
    from pr2_assembly import task_planning
    from pr2_assembly.model import load_task
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble
    from pr2_assembly.simulation import parse_faults

    task = load_task(folder)
    steps = len(task_planning.plan(task).steps)
    spec = fault_spec(kind, steps, seed)
    began, wall = time.process_time(), time.perf_counter()
    settings = Settings(seed=seed, attempts=1, faults=parse_faults(spec))
    report = assemble(task, settings, InProcessBackend(task), progress=stopping.stop_point)
    applied = any(f["applied"] for f in report.faults)
    recoveries = report.recoveries
    return {
        "world": task.name,
        "seed": seed,
        "fault": spec,
        "kind": kind,
        "applied": applied,
        "detected": applied and bool(report.events),
        "events": [e["event"] for e in report.events],
        "recovered": applied and bool(report.events) and report.success,
        "success": report.success,
        "replanned_s": [r["replanned_s"] for r in recoveries],
        "outcome": recoveries[-1]["outcome"] if recoveries else "",
        "message": report.message,
        "cpu_s": round(time.process_time() - began, 3),
        "wall_s": round(time.perf_counter() - wall, 1),
    }


def _row(kind: str, runs: list[dict]) -> dict:
    mine = [r for r in runs if r["kind"] == kind or kind == "all"]
    harmless = [r for r in mine if r["applied"] and not r["events"] and r["success"]]
    applied = [r for r in mine if r["applied"] and r not in harmless]
    detected = [r for r in applied if r["detected"]]
    recovered = [r for r in detected if r["recovered"]]
    replans = [s for r in mine for s in r["replanned_s"]]
    failed = [
        f"{r['world']} {r['fault']}: {r['outcome'] or r['message']}"[:120]
        for r in applied
        if not r["recovered"]
    ]
    return {
        "kind": kind,
        "faults": len(applied),
        "harmless": len(harmless),
        "not_applied": len(mine) - len(applied) - len(harmless),
        "detected": len(detected),
        "recovered": len(recovered),
        "rate": f"{len(recovered)}/{len(applied)}",
        "median_replan_s": round(statistics.median(replans), 2) if replans else float("nan"),
        "not_recovered": "; ".join(failed),
    }


def plot(rows: list[dict], path: Path) -> Path:
    """Bars a fault kind: faults that changed something, detected, recovered, and harmless."""
    plt = bench_plots._pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    x = np.arange(len(rows))
    for offset, key in enumerate(("faults", "detected", "recovered", "harmless")):
        values = [r[key] for r in rows]
        bars = ax.bar(x + (offset - 1.5) * 0.2, values, width=0.2, label=key)
        ax.bar_label(bars, fontsize=8)
    ax.set_xticks(x, [r["kind"] for r in rows])
    ax.set(ylabel="runs (one fault each)", title="bench recover: faults detected and recovered")
    ax.legend()
    return bench_plots._save(fig, path)


def fixed_base(folder: Path) -> bool:
    """The world's robot does every step from where it stands (a recovery replans no drive)."""
    from pr2_assembly import base_planning, task_planning
    from pr2_assembly.model import load_task

    task = load_task(folder)
    if task.robot is None:
        return False
    order = task_planning.plan(task)
    if not order.success:
        return False
    base = base_planning.plan(task, order.steps, seed=0)
    return base.success and not base.moves


def _job(job: tuple) -> dict:
    """:func:`run_one` of a sweep job (world folder, seed, kind), its outcome on stderr."""
    world, seed, kind = job
    result = run_one(Path(world), seed, kind)
    print(f"recover: {Path(world).name} seed {seed} {result['fault']}: {result['outcome']}", file=sys.stderr)
    return result


def _describe(job: tuple) -> str:
    return f"{Path(job[0]).name} {job[1]} {job[2]}"


def run(worlds_dir: Path, seeds=range(5), names=None, options=None) -> tuple[list[dict], str]:
    """Rows (one a fault kind, then all) and the last line (see the module docstring); every
    fixed-base world (:func:`fixed_base`) unless ``names`` are given; the runs go where
    ``options`` says (:class:`.sweep.Options`, the command's: workers, partial log, variant in
    its files' names, data folder, the command in its OMPL logs; default one worker), seed by
    seed, so that a sweep stopped early has every world at its first seeds in its partial log
    (``--resume`` runs only the others)."""
    options = options or sweep.Options(workers=1)
    worlds = sorted(p for p in Path(worlds_dir).iterdir() if (p / "task.yaml").is_file())
    worlds = [w for w in worlds if w.name in names] if names is not None else list(filter(fixed_base, worlds))
    label = "recover" if names is None else "-".join(["recover", *(w.name for w in worlds)])
    label = options.named(label)
    jobs = [(str(world), seed, kind) for seed in seeds for world in worlds for kind in KINDS]
    runs = sweep.run_sweep(_job, jobs, **options.engine(), desc="recover", describe=_describe)
    runs = sorted(runs, key=lambda r: (r["world"], r["seed"], KINDS.index(r["kind"])))
    bench_data.save(label, {"seeds": len(list(seeds)), "runs": runs}, options.data_dir)
    to_database(runs, label, options)
    rows = [_row(kind, runs) for kind in (*KINDS, "all")]
    plot(rows, bench_plots.PLOTS_DIR / f"{label}.png")
    total = rows[-1]
    line = (
        f"recover: faults={total['faults']} detected={total['detected']} recovered={total['recovered']} "
        f"rate={total['rate']} median_replan_s={total['median_replan_s']:.2f}"
    )
    return rows, line


OMPL_PROPERTIES = ompl_db.properties(
    "cpu_s",
    ("fault", "VARCHAR(64)", "fault"),
    ("applied", "BOOLEAN", "applied"),
    ("detected", "BOOLEAN", "detected"),
    ("recovered", "BOOLEAN", "recovered"),
    ("replanned_time", "REAL", "replanned_time_s"),
    ("replans", "INTEGER", "replans"),
    ("outcome", "VARCHAR(128)", "outcome"),
    ("message", "VARCHAR(512)", "message"),
)
"""A run's columns (issue 28 item 3): ``time`` is its CPU seconds, ``solved`` its success."""


def to_database(runs: list[dict], label: str, options=None) -> Path:
    """``runs`` as OMPL logs (experiment: the world; configuration: the fault kind) converted
    into ``bench/data/<label>.db``."""
    ompl_runs = [
        {
            **run,
            "planner": run["kind"],
            "replans": len(run["replanned_s"]),
            "replanned_time_s": sum(run["replanned_s"]),
        }
        for run in runs
    ]
    description = "one assembly with one fault injected, one attempt"
    return ompl_db.to_database(
        ompl_runs, label, options or sweep.Options(), OMPL_PROPERTIES, description=description
    )
