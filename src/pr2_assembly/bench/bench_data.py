"""Raw benchmark data: every bench saves what it measured under ``bench/data/<name>.json``.

The plots (:mod:`bench_plots`) are drawn from these files only, so a figure can always be traced
to the runs behind it and redrawn without re-running anything. Files written here:

* ``all.json``: ``{"runs": [{world, seed, method, planner, success, task_s, object_s, arm_s,
  sim_s, ...}]}`` (``bench all``, one entry a pipeline run);
* ``all.db``, ``kit.db`` (and ``all-<worlds>.db``): the same runs in OMPL's benchmark database
  (:mod:`ompl_db`); :func:`load` prefers it to the JSON for the runs, so that tables and plots
  are drawn from the database;
* ``object.json``: ``{"plans": [{world, planner, seed, parts, success, planning_time_s}]}``
  (``bench object``, one entry a whole-world object plan), and the same plans in ``object.db``,
  from which :func:`load` reads them;
* ``ik_times.json`` and ``ik_times_wall.json``: ``{solver: [ms, ...]}``, solvers ``closed_form``
  (this package), ``kdl`` and ``ikfast``; CPU and wall time of each solve in milliseconds
  (``bench ik``, :func:`bench_ik.write_times`); :func:`load` reads the CPU times from ``ik.db``
  when it exists.

A sweep of other arguments than its bench's defaults names its files ``<name>-<variant>``
(``furniture_bench-scale4.json``, :meth:`.sweep.Options.named`); the figures are drawn from the
default sweeps' files.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from pr2_assembly.model import PACKAGE_ROOT
from pr2_assembly.pipeline import write_text_atomic

DATA_DIR = PACKAGE_ROOT / "bench" / "data"


def _clean(value):
    """JSON has no NaN: non-finite floats become None; numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def save(name: str, data: dict, folder: Path = DATA_DIR) -> Path:
    """Write ``data`` to ``<folder>/<name>.json`` atomically; returns the path."""
    path = Path(folder) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(_clean(data), indent=1) + "\n")
    path.chmod(0o644)  # the temporary file's 0600 would keep the committed data private
    return path


def load(name: str, folder: Path = DATA_DIR) -> dict | None:
    """The data of ``<folder>/<name>.json``, or None when that bench has not saved any; its
    ``runs`` (``object``: its ``plans``) come from ``<name>.db`` when that OMPL database exists."""
    from pr2_assembly.bench import ompl_db

    path = Path(folder) / f"{name}.json"
    data = json.loads(path.read_text()) if path.is_file() else None
    database = path.with_suffix(".db")
    if name == "ik_times" and (Path(folder) / "ik.db").is_file():
        return _ik_times(Path(folder) / "ik.db")
    if data is not None and database.is_file():
        if name == "object":
            data["plans"] = ompl_db.load_runs(database, OBJECT_PROPERTIES)
        elif name == "scale":  # its own columns: make_task and the stages, a run a kind and size
            data["runs"] = scale_runs(database)
        elif "runs" in data:
            data["runs"] = ompl_db.load_runs(database)
    return data


def _ik_times(database: Path) -> dict:
    """``{solver: [CPU ms, ...]}`` (the targets' order) from ``ik.db``, as ``ik_times.json``."""
    from pr2_assembly.bench import ompl_db

    times = {}
    for run in sorted(ompl_db.load_runs(database, IK_PROPERTIES), key=lambda r: r["seed"]):
        times.setdefault(run["planner"], []).append(round(1e3 * run["time_s"], 4))
    return times


# the columns of bench_ik's and bench_object's runs that the figures need
IK_PROPERTIES = (("time", "REAL", "time_s"), ("seed", "INTEGER", "seed"))
OBJECT_PROPERTIES = (
    ("time", "REAL", "planning_time_s"),
    ("solved", "BOOLEAN", "success"),
    ("seed", "INTEGER", "seed"),
    ("parts", "INTEGER", "parts"),
)


SCALE_PROPERTIES = (
    ("time", "REAL", "total_s"),
    ("solved", "BOOLEAN", "success"),
    ("seed", "INTEGER", "seed"),
    ("parts", "INTEGER", "parts"),
    *((f"{stage}_time", "REAL", f"{stage}_s") for stage in ("make_task", "task", "base", "object", "arm")),
    *((f"{stage}_cpu_time", "REAL", f"{stage}_cpu_s") for stage in ("make_task", "task", "base")),
    ("message", "VARCHAR(512)", "message"),
)
"""A ``bench scale`` run's columns: ``time`` is make_task's and the four planning stages' seconds
(wall); ``*_cpu_time``: the CPU seconds of the run's process in make_task, task and base planning
(on cores other runs share, wall seconds grow with the load, CPU seconds do not)."""


def scale_runs(database: Path) -> list[dict]:
    """The runs of ``scale.db`` as ``bench scale`` run dicts (``kind`` and ``n`` from the
    experiment ``<kind>_n<N>``), in the database's order."""
    from pr2_assembly.bench import ompl_db

    runs = []
    for run in ompl_db.load_runs(database, SCALE_PROPERTIES):
        kind, _, n = run["world"].rpartition("_n")
        runs.append({**run, "kind": kind, "n": int(n)})
    return runs
