"""``bench scale``: how the planning stages grow with the size of the furniture.

For each size N, a shelf of N inner boards (a row of bookcases of up to four boards each on one
plinth, so that it stays within the arms' reach however many boards:
:mod:`pr2_assembly.scenes.bookcase_row`) and a table of N parts (a top and N - 1 legs spread
round its rim: :func:`write_table`) are handed to ``make_task`` as a new user would hand an
assembled model: a YAML of ``{name, mesh, pose}`` with every part at its assembled pose. The
task folder make_task writes is then planned by the pipeline up to the arm stage (one attempt,
no simulation). make_task lays the tables out on ``worlds/island_table`` (floor on every side,
the scene of the kit's full-size furniture) and the shelves on that island table grown to hold
the row, with a parts table as long across an aisle where make_task lays each part across from
its slot (:func:`pr2_assembly.scenes.bookcase_row.write_scene`). Per size: make_task, task,
base, object and arm planning seconds, each divided by the number of parts, saved to
``bench/data/scale.json`` and drawn on a log-log plot (:func:`bench_plots.plot_scale`). The
sizes run through :func:`sweep.run_sweep`. Every run is also an OMPL benchmark run (experiment
``<kind>_n<N>``, configuration ``verified_RRTConnect``, the pipeline's defaults) in
``out/bench/scale/ompl_logs/``, converted into ``bench/data/scale.db``; the table and the line
are drawn from that database.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import yaml

from pr2_assembly.bench import bench_data, ompl_db, sweep
from pr2_assembly.scenes import (
    BOOKCASE_ROW_ROOM_M,
    bookcase_row_parts,
    write_bookcase_row,
    write_bookcase_row_scene,
)

SIZES = (2, 4, 8, 16, 32)
STAGES = ("make_task", "task", "base", "object", "arm")
CPU_STAGES = STAGES[:3]
"""Stages whose CPU seconds (``<stage>_cpu_s``: the run's process and its children, CoACD's,
:meth:`Stopwatch.elapsed`) are
kept beside their wall seconds: on cores that other runs share, a process gets a fraction of a
core and its wall seconds grow with the load (and the OMPL budgets are wall seconds)."""
SCENE = "worlds/island_table"  # floor all round the table: the base walks round the tables
MAKE_TASK_S_PER_PART = 10.0
"""make_task's time limit a part (s; at least its default 120 s): twice the target, so that a
large model is measured rather than stopped by the limit a user's single model gets."""


TABLE_TOP_M = (0.6, 0.4, 0.025)  # x, y, z extents of the generated tables' top (up to 16 parts)
TABLE_LEG_M = (0.03, 0.03, 0.25)
LEG_INSET_M = 0.035  # leg centres this far inside the top's edge
LEG_PITCH_M = 0.1
"""Least distance of neighbouring legs along the rim: a top too small for its legs grows (at 5.5
cm, 31 legs on the 0.6 m top overlapped at its corners and left no room for the fingers)."""


def table_top(count: int) -> tuple[float, float, float]:
    """Extents (m) of the top of a table with ``count`` legs: :data:`TABLE_TOP_M`, grown in x
    and y alike until the legs are :data:`LEG_PITCH_M` apart round the rim."""
    inner = np.array(TABLE_TOP_M[:2]) - 2.0 * LEG_INSET_M
    grow = max(1.0, LEG_PITCH_M * count / (2.0 * inner.sum()))
    x, y = np.round(inner * grow + 2.0 * LEG_INSET_M, 6)
    return float(x), float(y), TABLE_TOP_M[2]


def _leg_positions(count: int) -> list[tuple[float, float]]:
    """``count`` (x, y) leg centres spread evenly round a rectangle inside the top's edge."""
    half = np.array(table_top(count)[:2]) / 2.0 - LEG_INSET_M
    corners = [(-half[0], -half[1]), (half[0], -half[1]), (half[0], half[1]), (-half[0], half[1])]
    sides = [(np.array(corners[k]), np.array(corners[(k + 1) % 4])) for k in range(4)]
    perimeter = 4.0 * (half[0] + half[1])
    positions = []
    for k in range(count):  # arc length from the first corner, so that one leg is always there
        t = perimeter * k / count
        for a, b in sides:
            length = float(np.linalg.norm(b - a))
            if t <= length + 1e-12:
                positions.append(tuple(np.round(a + (b - a) * t / length, 6)))
                break
            t -= length
    return positions


def write_table(n: int, folder: Path) -> Path:
    """An assembled table of ``n`` parts (a top and ``n - 1`` legs round its rim) as
    ``folder/table_n<n>/assembled.yaml`` with one box mesh a part."""
    import trimesh

    root = Path(folder) / f"table_n{n}"
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(table_top(n - 1)).export(root / "meshes" / "top.stl")
    trimesh.creation.box(TABLE_LEG_M).export(root / "meshes" / "leg.stl")
    top_z = TABLE_LEG_M[2] + TABLE_TOP_M[2] / 2.0
    entries = [{"name": "top", "mesh": "meshes/top.stl", "pose": [0.0, 0.0, top_z, 0.0, 0.0, 0.0]}]
    entries += [
        {
            "name": f"leg_{k + 1}",
            "mesh": "meshes/leg.stl",
            "pose": [float(x), float(y), TABLE_LEG_M[2] / 2, 0, 0, 0],
        }
        for k, (x, y) in enumerate(_leg_positions(n - 1))
    ]
    path = root / "assembled.yaml"
    path.write_text(yaml.safe_dump({"parts": entries}, sort_keys=False))
    return path


ASSEMBLIES = {  # kind -> (writer of the assembled model, parts of size N, writer of its scene)
    "shelf": (write_bookcase_row, bookcase_row_parts, write_bookcase_row_scene),
    "table": (write_table, lambda n: n, lambda _n, _folder: SCENE),
}
MAKE_TASK_OPTIONS = {"shelf": {"assembly_room_m": BOOKCASE_ROW_ROOM_M}}
"""make_task's options a kind: the shelves' boards slide in from the side (see ROW_ROOM_M)."""


def run_size(job: tuple[str, int, int]) -> dict:
    """(kind, N, seed) -> seconds of each stage for that assembly of size N (see module doc)."""
    from pr2_assembly.authoring import DEFAULT_TIME_LIMIT_S, make_task
    from pr2_assembly.model import load_task
    from pr2_assembly.model.busy_cores import Stopwatch
    from pr2_assembly.model.errors import AssemblyError
    from pr2_assembly.pipeline import InProcessBackend, Settings, assemble

    kind, n, seed = job
    write, parts, scene = ASSEMBLIES[kind]
    row = {"kind": kind, "n": n, "parts": parts(n), "seed": seed, **{f"{s}_s": math.nan for s in STAGES}}
    with tempfile.TemporaryDirectory(prefix=f"bench_scale_{kind}_{n}_") as tmp:
        clock = Stopwatch.start()
        try:
            limit = max(DEFAULT_TIME_LIMIT_S, MAKE_TASK_S_PER_PART * parts(n))
            make_task(
                write(n, Path(tmp)),
                Path(tmp) / "task",
                scene=scene(n, Path(tmp)),
                seed=seed,
                time_limit_s=limit,
                **MAKE_TASK_OPTIONS.get(kind, {}),
            )
        except AssemblyError as exc:  # its time still counts: a user waited that long for it
            wall_s, cpu_s = clock.elapsed()
            return {
                **row,
                "make_task_s": wall_s,
                "make_task_cpu_s": cpu_s,
                "success": False,
                "message": f"make_task: {exc}",
            }
        row["make_task_s"], row["make_task_cpu_s"] = clock.elapsed()
        task = load_task(Path(tmp) / "task")
        settings = Settings(seed=seed, stop_after="arm", attempts=1, simulate=False)
        report = assemble(task, settings, InProcessBackend(task), progress=lambda _message: None)
    row.update({f"{s}_s": report.timings_s.get(s, math.nan) for s in STAGES[1:]})
    row.update({f"{s}_cpu_s": report.cpu_s.get(s, math.nan) for s in CPU_STAGES[1:]})
    return {**row, "success": report.success, "message": report.message}


def growth_exponent(parts, seconds) -> float:
    """The slope of log(seconds) against log(parts) (1: linear), NaN with under two points."""
    points = [(math.log(p), math.log(s)) for p, s in zip(parts, seconds) if s and s > 0 and math.isfinite(s)]
    if len(points) < 2:
        return math.nan
    x, y = np.array(points).T
    return float(np.polyfit(x, y, 1)[0])


def _per_part(rows: list[dict], stage: str, unit: str = "s") -> str:
    return ",".join(f"{_number(r.get(f'{stage}_{unit}')) / r['parts']:.2f}" for r in rows)


def _number(value) -> float:
    return math.nan if value is None else float(value)


def _line(kind: str, runs: list[dict]) -> str:
    """``<kind>: n=... make_task_s_per_part=... task_s_per_part=... base_s_per_part=... cpu
    make_task_cpu_s_per_part=... task_cpu_s_per_part=... base_cpu_s_per_part=... exponent
    make_task=... ... cpu_exponent make_task=... ...`` for the runs of one kind of assembly."""
    mine = [r for r in runs if r["kind"] == kind]
    per_part = " ".join(f"{s}_s_per_part={_per_part(mine, s)}" for s in CPU_STAGES)
    per_part += " cpu " + " ".join(f"{s}_cpu_s_per_part={_per_part(mine, s, 'cpu_s')}" for s in CPU_STAGES)
    exponents = {s: growth_exponent([r["parts"] for r in mine], [r[f"{s}_s"] for r in mine]) for s in STAGES}
    cpu = {
        s: growth_exponent([r["parts"] for r in mine], [_number(r.get(f"{s}_cpu_s")) for r in mine])
        for s in CPU_STAGES
    }
    text = f"{kind}: n={','.join(str(r['n']) for r in mine)} {per_part} exponent "
    text += " ".join(f"{s}={e:.2f}" for s, e in exponents.items())
    return text + " cpu_exponent " + " ".join(f"{s}={e:.2f}" for s, e in cpu.items())


def run(
    sizes=SIZES, seed: int = 0, options: sweep.Options | None = None, kinds=tuple(ASSEMBLIES)
) -> tuple[list[dict], str]:
    """Rows (one a kind and size, seconds per part) and the line
    ``scale: shelf: n=... make_task_s_per_part=... task_s_per_part=... base_s_per_part=... exponent
    ...; table: n=...``."""
    options = options or sweep.Options()
    jobs = [(kind, n, seed) for kind in kinds for n in sizes]
    describe = lambda job: f"{job[0]} N={job[1]}"  # noqa: E731
    parts = lambda job: ASSEMBLIES[job[0]][1](job[1])  # noqa: E731 (the largest first: shortest sweep)
    engine = {**options.engine(), "desc": "bench scale", "describe": describe, "cost": parts}
    runs = sweep.run_sweep(run_size, jobs, **engine)
    bench_data.save(options.named("scale"), {"seed": seed, "runs": runs}, options.data_dir)
    runs = from_database(to_database(runs, options), jobs)
    return [_row(r) for r in runs], "scale: " + "; ".join(_line(kind, runs) for kind in kinds)


OMPL_PROPERTIES = bench_data.SCALE_PROPERTIES
PLANNER = {"method": "verified", "planner": "RRTConnect"}  # the pipeline's defaults


def to_database(runs: list[dict], options: sweep.Options) -> Path:
    """``runs`` as OMPL logs (experiment ``<kind>_n<N>``) converted into ``scale.db``."""
    ompl_runs = [
        {
            **run,
            **PLANNER,
            "world": f"{run['kind']}_n{run['n']}",
            "total_s": sum(map(ompl_db.number, _seconds(run))),
        }
        for run in runs
    ]
    description = "make_task of a generated assembled model, then planning up to the arm stage"
    return ompl_db.to_database(
        ompl_runs, options.named("scale"), options, OMPL_PROPERTIES, description=description
    )


def _seconds(run: dict) -> list[float]:
    return [run[f"{stage}_s"] for stage in STAGES]


def from_database(database: Path, jobs: list[tuple]) -> list[dict]:
    """The runs of ``scale.db`` back as :func:`run_size` dicts, in the order of ``jobs``."""
    runs = {(r["kind"], r["n"], r["seed"]): r for r in bench_data.scale_runs(database)}
    return [runs[job] for job in jobs]


def _row(run: dict) -> dict:
    row = {"kind": run.get("kind", "shelf"), "N": run["n"], "parts": run["parts"], "success": run["success"]}
    row.update({f"{s}_s_per_part": round(run[f"{s}_s"] / run["parts"], 3) for s in STAGES})
    row.update(
        {f"{s}_cpu_s_per_part": round(_number(run.get(f"{s}_cpu_s")) / run["parts"], 3) for s in CPU_STAGES}
    )
    row["message"] = run["message"][:120]
    return row
