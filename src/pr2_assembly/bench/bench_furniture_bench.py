"""``bench furniture-bench``: FurnitureBench's eight models through make_task and the pipeline.

Each model is imported (:mod:`pr2_assembly.authoring.furniture_bench`) at ``scale`` and given to
make_task on ``worlds/table`` (scale 1, the kit's real size) or ``worlds/island_table`` (larger
scales, a base that walks round the table); every task made is assembled on each seed. The raw
runs go to ``bench/data/furniture_bench.json`` (``furniture_bench-<variant>.json`` for other
arguments than the defaults: :meth:`.sweep.Options.named`); :func:`plot` draws the per-model
success. The tasks made are saved in the sweep's partial log with its runs, so ``--resume``
makes only the tasks it had not made, from the same code, scene and FurnitureBench files
(:func:`make_one`).
"""

from __future__ import annotations

import functools
import tempfile
from collections import Counter
from pathlib import Path

from pr2_assembly.bench import bench_data, ompl_db, run_keys, sweep
from pr2_assembly.bench.bench_all import run_one
from pr2_assembly.model import PACKAGE_ROOT
from pr2_assembly.model.errors import AssemblyError

PLOTS_DIR = PACKAGE_ROOT / "bench" / "plots"
NAME = "furniture_bench"  # of its data, database and figure (options.named: with its variant)


def scene_for(scale: float) -> Path:
    """worlds/table at the kit's size, worlds/island_table when the models are scaled up."""
    return PACKAGE_ROOT / "worlds" / ("table" if scale <= 1.0 else "island_table")


def _make(model: str, scale: float, out: Path, scene: Path) -> str:
    """'' when make_task wrote the task, else its one-line error."""
    from pr2_assembly.authoring import furniture_bench_source, make_task

    try:
        make_task(furniture_bench_source(model, scale), out, scene=scene)
    except AssemblyError as error:
        return str(error)
    return ""


def _reason(message: str) -> str:
    """A failure message cut to its kind (the words before the first colon or parenthesis);
    a budget spent on busy cores (:mod:`pr2_assembly.model.busy_cores`) is counted apart."""
    kind = message.split(":")[0].split("(")[0].strip()[:60] or "?"
    return f"{kind} (busy cores)" if "(busy cores:" in message else kind


def make_one(job: tuple, root: Path | None = None) -> tuple[str, sweep.TaskBundle | None]:
    """One model's make_task, ``(model, scale, scene, files)`` -> (its one-line error, "" when
    made; the task folder's files as a :class:`sweep.TaskBundle`, None when not made). The job
    names every input of make_task besides the code (:func:`make_inputs`: the scene, shipped,
    and the digest of FurnitureBench's files, which make_task reads where it runs), so a
    resumed sweep reuses a task only
    when it would make the same one. The task is written in a temporary folder (under ``root``:
    the sweep's own, which removes what a killed worker left) of the process that runs this
    (maybe another machine) and comes back packed: the partial log saves the whole task and a
    resumed sweep reuses it instead of making it again (minutes a model)."""
    model, scale, scene, _files = job  # make_task reads the files itself; their digest keys it
    with tempfile.TemporaryDirectory(prefix="furniture_bench_make_", dir=root) as folder:
        out = Path(folder) / model
        error = _make(model, scale, out, sweep.unpack(scene, Path(folder) / "scene"))
        return error, (None if error else sweep.bundle(out))


def make_inputs(scale: float) -> tuple[sweep.TaskBundle, dict[str, str]]:
    """What make_task reads besides the code and the job's model and scale: the scene
    (:func:`scene_for`, packed: a cluster's worker needs no worlds) and the digest of
    FurnitureBench's files (:func:`pr2_assembly.authoring.furniture_bench_files`); read once a
    sweep."""
    from pr2_assembly.authoring import furniture_bench_files

    files = run_keys.folder_digest(furniture_bench_files())
    return sweep.bundle(scene_for(scale)), {"furniture_bench": files}


def _worth_keeping(result: tuple) -> bool:
    """A make_task whose budget was spent on busy cores (:mod:`pr2_assembly.model.busy_cores`)
    is not saved: it failed for the machine's load of the moment, and a resume makes it again."""
    return "(busy cores:" not in result[0]


def make_tasks(scale: float, options: sweep.Options) -> tuple[dict[str, str], dict[str, sweep.TaskBundle]]:
    """make_task of every model at ``scale`` through :func:`sweep.run_sweep` (saved in
    ``options.partial``, so a resumed sweep makes only the tasks it had not made):
    ``({model: make_task's error, "" when made}, {model: its task, packed})``."""
    from pr2_assembly.authoring import FURNITURE_BENCH_MODELS as MODELS

    inputs = make_inputs(scale)
    with tempfile.TemporaryDirectory(prefix="furniture_bench_make_") as parent:
        # local workers write under this process's folder (a cluster's, in their own)
        make = make_one if options.scheduler else functools.partial(make_one, root=Path(parent))
        written = sweep.run_sweep(
            make,
            [(model, scale, *inputs) for model in MODELS],
            **options.engine(),
            desc=f"furniture-bench make_task (scale {scale:g})",
            describe=lambda job: job[0],
            keep=_worth_keeping,
        )
    errors = {model: error for model, (error, _task) in zip(MODELS, written)}
    return errors, {model: task for model, (error, task) in zip(MODELS, written) if not error}


def run(seeds, scale: float = 1.0, options: sweep.Options | None = None) -> tuple[list[dict], str]:
    """Rows (one a model) and the summary line. make_task of every model (:func:`make_tasks`),
    then every run of every task made, go through :func:`sweep.run_sweep` (``options``: workers
    or a Dask scheduler, and the partial log). The runs also go to
    ``bench/data/furniture_bench.db`` (OMPL's format), from which the rows of the models whose
    task was made are drawn; a model without a task keeps make_task's error."""
    options = options or sweep.Options(workers=1)
    errors, tasks = make_tasks(scale, options)
    with tempfile.TemporaryDirectory(prefix="furniture_bench_") as folder:
        # a cluster's workers get the packed task with each job; local runs read it unpacked
        # here, whose files, hence the runs' keys (run_keys.job_key), are the bundle's
        task_of = {
            m: t if options.scheduler else str(sweep.unpack(t, Path(folder))) for m, t in tasks.items()
        }
        jobs = [(task_of[m], seed, "verified", "RRTConnect") for m in tasks for seed in seeds]
        model_of = {t.name: m for m, t in tasks.items()}
        runs = sweep.run_sweep(
            run_one, jobs, **options.engine(), desc="furniture-bench runs", describe=_describe
        )
        runs = [{**r, "model": model_of[sweep.folder_name(job[0])]} for r, job in zip(runs, jobs)]
    rows = _rows(errors, runs, options)
    saved = {"scale": scale, "seeds": list(seeds), "rows": rows, "runs": [_without_plan(r) for r in runs]}
    bench_data.save(options.named(NAME), saved, options.data_dir)
    plot(rows, scale, PLOTS_DIR / f"{options.named(NAME)}.png")
    made = sum(r["task"] == "made" for r in rows)
    ok = sum(r["assembled"] for r in rows)
    line = f"furniture_bench: models={len(rows)} tasks={made} assembled_runs={ok}/{len(runs)} scale={scale:g}"
    return rows, line


def _describe(job: tuple) -> str:
    return f"{sweep.folder_name(job[0])} seed {job[1]}"


def _rows(errors: dict, runs: list[dict], options: sweep.Options) -> list[dict]:
    """A row a model (``errors``: make_task's error of each, "" when made) from its runs as
    ``furniture_bench.db`` holds them (the experiment is the made task's name)."""
    if not runs:  # no task made: no run to write, every row is make_task's error
        return [_row(model, error, []) for model, error in errors.items()]
    database = ompl_db.to_database(
        [_without_plan(r) for r in runs],
        options.named(NAME),
        options,
        description="make_task, then the pipeline",
    )
    back = ompl_db.load_runs(database)
    world = {r["model"]: r["world"] for r in runs}
    return [_row(m, error, [r for r in back if r["world"] == world.get(m)]) for m, error in errors.items()]


def _without_plan(run: dict) -> dict:
    return {k: v for k, v in run.items() if k != "plan"}


def _row(model: str, error: str, runs: list[dict]) -> dict:
    failures = Counter(_reason(r["message"]) for r in runs if not r["success"])
    errors = [r["max_err_m"] for r in runs if r["success"]]
    return {
        "model": model,
        "task": "made" if not error else f"no: {error[:90]}",
        "assembled": sum(bool(r["success"]) for r in runs),
        "runs": len(runs),
        "worst_err_mm": round(1000 * max(errors), 2) if errors else float("nan"),
        "failures": "; ".join(f"{k} x{n}" for k, n in failures.most_common()) or "-",
    }


def plot(rows: list[dict], scale: float, path: Path = PLOTS_DIR / f"{NAME}.png") -> Path:
    """Bar chart: runs assembled per model (a missing task drawn as an empty bar, labelled)."""
    from pr2_assembly.bench.bench_plots import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 3.8))
    names = [r["model"] for r in rows]
    bars = ax.bar(names, [r["assembled"] for r in rows], color="#4c78a8")
    for bar, row in zip(bars, rows):
        label = f"{row['assembled']}/{row['runs']}" if row["task"] == "made" else "no task"
        ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() + 0.05, label, ha="center")
    top = max([1, *(r["runs"] for r in rows)]) * 1.15
    ax.set(ylim=(0, top), ylabel="runs assembled", title=f"FurnitureBench models, scale {scale:g}")
    ax.tick_params(axis="x", rotation=20)
    return _save(fig, path)
