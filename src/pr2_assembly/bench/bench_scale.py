"""``bench scale``: how the planning stages grow with the size of the furniture.

For each size N, a bookshelf with N inner shelves (N + 4 parts: bottom, two sides, top and the
shelves; :func:`bench_task.write_shelf`) is handed to ``make_task`` as a new user would hand an
assembled model: a YAML of ``{name, mesh, pose}`` with every part at its assembled pose. The task
folder make_task writes is then planned by the pipeline up to the arm stage (one attempt, no
simulation). make_task lays the shelf out on ``worlds/island_table`` (floor on every side, the
scene of the kit's full-size furniture), so that a shelf taller than a fixed base's reach is still
a task. Per size: make_task, task, base, object and arm planning seconds, each divided by
the number of parts, saved to ``bench/data/scale.json`` and drawn on a log-log plot
(:func:`bench_plots.plot_scale`). The sizes run through :func:`sweep.run_sweep`.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from pr2_assembly.bench import bench_data, sweep

SIZES = (2, 4, 8, 16, 32)
STAGES = ("make_task", "task", "base", "object", "arm")
FIXED_PARTS = 4  # bottom, two sides, top
SCENE = "worlds/island_table"  # floor all round the table: the base walks round a tall shelf


def write_assembled(n: int, folder: Path) -> Path:
    """The assembled shelf with ``n`` inner shelves as ``folder/assembled.yaml`` (+ meshes)."""
    from pr2_assembly.bench.bench_task import write_shelf

    task_folder = write_shelf(n, Path(folder) / f"shelf_n{n}")
    parts = yaml.safe_load((task_folder / "task.yaml").read_text())["parts"]
    entries = [{"name": p["name"], "mesh": p["mesh"], "pose": p["goal"]} for p in parts]
    path = task_folder / "assembled.yaml"
    path.write_text(yaml.safe_dump({"parts": entries}, sort_keys=False))
    return path


def run_size(job: tuple[int, int]) -> dict:
    """(N, seed) -> seconds of each stage for the shelf with N inner shelves (see module doc)."""
    from pr2_assembly.model import load_task
    from pr2_assembly.model.errors import AssemblyError
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble
    from pr2_assembly.scenes import make_task

    n, seed = job
    row = {"n": n, "parts": n + FIXED_PARTS, "seed": seed, **{f"{s}_s": math.nan for s in STAGES}}
    with tempfile.TemporaryDirectory(prefix=f"bench_scale_{n}_") as tmp:
        began = time.perf_counter()
        try:
            make_task(write_assembled(n, Path(tmp)), Path(tmp) / "task", scene=SCENE, seed=seed)
        except AssemblyError as exc:  # its time still counts: a user waited that long for it
            return {
                **row,
                "make_task_s": time.perf_counter() - began,
                "success": False,
                "message": f"make_task: {exc}",
            }
        row["make_task_s"] = time.perf_counter() - began
        task = load_task(Path(tmp) / "task")
        settings = Settings(seed=seed, stop_after="arm", attempts=1, simulate=False)
        report = assemble(task, settings, InProcessBackend(task), progress=lambda _message: None)
    row.update({f"{s}_s": report.timings_s.get(s, math.nan) for s in STAGES[1:]})
    return {**row, "success": report.success, "message": report.message}


def growth_exponent(parts, seconds) -> float:
    """The slope of log(seconds) against log(parts) (1: linear), NaN with under two points."""
    points = [(math.log(p), math.log(s)) for p, s in zip(parts, seconds) if s and s > 0 and math.isfinite(s)]
    if len(points) < 2:
        return math.nan
    x, y = np.array(points).T
    return float(np.polyfit(x, y, 1)[0])


def _per_part(rows: list[dict], stage: str) -> str:
    return ",".join(f"{r[f'{stage}_s'] / r['parts']:.2f}" for r in rows)


def run(sizes=SIZES, seed: int = 0, options: sweep.Options | None = None) -> tuple[list[dict], str]:
    """Rows (one a size, seconds per part) and the line ``scale: n=... make_task_s_per_part=...
    task_s_per_part=... base_s_per_part=...``."""
    options = options or sweep.Options()
    jobs = [(n, seed) for n in sizes]
    runs = sweep.run_sweep(
        run_size, jobs, **options.engine(), desc="bench scale", describe=lambda j: f"N={j[0]}"
    )
    bench_data.save("scale", {"seed": seed, "runs": runs}, options.data_dir)
    rows = [_row(r) for r in runs]
    exponents = {s: growth_exponent([r["parts"] for r in runs], [r[f"{s}_s"] for r in runs]) for s in STAGES}
    line = f"scale: n={','.join(str(n) for n in sizes)} " + " ".join(
        f"{s}_s_per_part={_per_part(runs, s)}" for s in ("make_task", "task", "base")
    )
    line += " exponent " + " ".join(f"{s}={e:.2f}" for s, e in exponents.items())
    return rows, line


def _row(run: dict) -> dict:
    row = {"N": run["n"], "parts": run["parts"], "success": run["success"]}
    row.update({f"{s}_s_per_part": round(run[f"{s}_s"] / run["parts"], 3) for s in STAGES})
    row["message"] = run["message"][:120]
    return row
