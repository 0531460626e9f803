"""Task-planning benchmark: both methods on every world, and shelves with N inner boards.

Times are the median wall-clock ``planning_time_s`` of ``repeats`` calls of
:func:`pr2_assembly.task_planning.task_planner.plan` (loading the task folder is not timed).

The generated shelves come from :func:`pr2_assembly.scenes.builders.bookshelf` with three changes that
keep them valid task folders for any N: the shelves start 0.6 m to the left of their goals (the
builder's rack puts shelf 3 on the top's rack slot and, from shelf 7 on, past the table's edge),
the board rack obstacle is dropped with them, and the workspace ceiling is raised to hold a frame of
0.11 m per shelf. The starts are free, so the figures measure ordering, not parking.
"""

from __future__ import annotations

import logging
import statistics
import tempfile
from pathlib import Path

import yaml

from pr2_assembly import scenes, task_planning
from pr2_assembly.bench import ompl_db, sweep
from pr2_assembly.model import load_task

_LOG = logging.getLogger(__name__)
METHODS = ("verified", "heuristic")
SHELF_START_OFFSET_Y = 0.6
CEILING_PER_SHELF_M = 0.11


def write_shelf(n: int, folder: Path) -> Path:
    """Write a bookshelf task with ``n`` inner shelves into ``folder`` (see the module docstring)."""
    scene = scenes.bookshelf(n_shelves=n, name=f"shelf_n{n}")
    for entry in scene.parts:
        if entry["name"].startswith("shelf_"):
            goal = entry["goal"]
            entry["initial"] = [goal[0], goal[1] + SHELF_START_OFFSET_Y, *goal[2:]]
    scene.obstacles = [o for o in scene.obstacles if o["name"] != "board_rack"]
    scene.meshes.pop("board_rack", None)
    scene.write(folder)
    data = yaml.safe_load((folder / "task.yaml").read_text())
    data["workspace"]["upper"][2] = max(data["workspace"]["upper"][2], 1.0 + CEILING_PER_SHELF_M * n)
    (folder / "task.yaml").write_text(yaml.safe_dump(data, sort_keys=False, width=120))
    return folder


def time_plan(task, method: str, repeats: int) -> dict:
    """One table row: success, step counts and median planning time (s) of ``repeats`` runs
    (``times_s``: every run's time)."""
    results = [task_planning.plan(task, method=method) for _ in range(repeats)]
    plan = results[-1]
    return {
        "world": task.name,
        "method": method,
        "success": plan.success,
        "steps": len(plan.steps),
        "prepare": sum(s.stage == "prepare" for s in plan.steps),
        "heuristic_feasible": plan.heuristic_feasible,
        "time_s": statistics.median(r.planning_time_s for r in results),
        "times_s": [r.planning_time_s for r in results],
    }


def time_world(job: tuple) -> list[dict]:
    """(task folder, bundle or shelf size N, repeats) -> the rows of both methods."""
    source, repeats = job
    with tempfile.TemporaryDirectory(prefix="bench_task_") as tmp:
        if isinstance(source, int):  # a generated shelf, written where the job runs
            folder = write_shelf(source, Path(tmp) / f"shelf_n{source}")
        else:
            folder = sweep.unpack(source) if isinstance(source, sweep.TaskBundle) else source
        task = load_task(folder)
        rows = [time_plan(task, method, repeats) for method in METHODS]
    _LOG.info("task bench %s: %s", task.name, ", ".join(f"{r['method']} {r['time_s']:.3f} s" for r in rows))
    return rows


OMPL_PROPERTIES = ompl_db.properties(
    "time_s",
    ("steps", "INTEGER", "steps"),
    ("prepare_steps", "INTEGER", "prepare"),
    ("heuristic_feasible", "BOOLEAN", "heuristic_feasible"),
)


def _ompl_runs(rows: list[dict]) -> list[dict]:
    """One OMPL run a timed call (``seed``: the repeat's index; the planner is the method)."""
    keys = ("world", "success", "steps", "prepare", "heuristic_feasible")
    return [
        {**{k: r[k] for k in keys}, "planner": r["method"], "seed": k, "time_s": t}
        for r in rows
        for k, t in enumerate(r["times_s"])
    ]


def run(
    worlds_dir: Path, sizes=(2, 5, 10, 20, 40), repeats: int = 3, options: sweep.Options | None = None
) -> tuple[list[dict], str]:
    """Benchmark every world folder under ``worlds_dir`` and the generated shelves.

    Returns
    -------
    rows : list of dict
        ``world, method, success, steps, prepare, heuristic_feasible, time_s`` per (world, method).
    last_line : str
        ``task: worlds=<n> ok=<n> max_s=<t> n40_s=<t>``: worlds planned, worlds where both
        methods succeed, slowest world plan (s), verified time of the largest shelf (s).
    """
    options = options or sweep.Options(workers=1)
    folders = sorted(p for p in Path(worlds_dir).iterdir() if (p / "task.yaml").is_file())
    sources = [sweep.bundle(f) if options.scheduler else str(f) for f in folders] + list(sizes)
    describe = lambda job: str(job[0]) if isinstance(job[0], int) else sweep.folder_name(job[0])  # noqa: E731
    jobs = [(source, repeats) for source in sources]
    results = sweep.run_sweep(time_world, jobs, **options.engine(), desc="bench task", describe=describe)
    runs = ompl_db.load_runs(_to_database([r for rs in results for r in rs], options), OMPL_PROPERTIES)
    # the table from the database, in the sweep's order: the worlds, then the shelves by size
    keys = [(r["world"], r["method"]) for rs in results for r in rs]
    rows = _rows(runs, keys)
    world_rows = [rows[2 * k : 2 * k + 2] for k in range(len(folders))]
    ok = sum(all(r["success"] for r in pair) for pair in world_rows)
    max_s = max((r["time_s"] for pair in world_rows for r in pair), default=0.0)
    largest = float("nan")
    if sizes:
        verified = rows[-len(METHODS)]
        largest = verified["time_s"] if verified["success"] else float("inf")
    return (
        rows,
        f"task: worlds={len(folders)} ok={ok} max_s={max_s:.3f} n40_s={largest:.3f}",
    )


def _rows(runs: list[dict], keys: list[tuple]) -> list[dict]:
    """A table row a (world, method) of ``keys`` from its timed calls in ``task.db``: median
    time; success, step counts and heuristic feasibility of the last call."""
    groups = {key: [] for key in keys}
    for run in sorted(runs, key=lambda r: r["seed"]):
        groups[run["world"], run["planner"]].append(run)
    rows = []
    for (world, method), mine in groups.items():
        last = mine[-1]
        row = {"world": world, "method": method, **{k: last[k] for k in ("success", "steps", "prepare")}}
        row |= {"heuristic_feasible": last["heuristic_feasible"]}
        rows.append(row | {"time_s": statistics.median(r["time_s"] for r in mine)})
    return rows


def _to_database(rows: list[dict], options: sweep.Options) -> Path:
    description = "task planning (order of moves) of the whole task, one call a run"
    return ompl_db.to_database(
        _ompl_runs(rows), options.named("task"), options, OMPL_PROPERTIES, description=description
    )
