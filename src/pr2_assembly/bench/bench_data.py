"""Raw benchmark data: every bench saves what it measured under ``bench/data/<name>.json``.

The plots (:mod:`bench_plots`) are drawn from these files only, so a figure can always be traced
to the runs behind it and redrawn without re-running anything. Files written here:

* ``all.json``: ``{"runs": [{world, seed, method, planner, success, task_s, object_s, arm_s,
  sim_s, ...}]}`` (``bench all``, one entry a pipeline run);
* ``all.db``, ``kit.db`` (and ``all-<worlds>.db``): the same runs in OMPL's benchmark database
  (:mod:`ompl_db`); :func:`load` prefers it to the JSON for the runs, so that tables and plots
  are drawn from the database;
* ``object.json``: ``{"plans": [{world, planner, seed, parts, success, planning_time_s}]}``
  (``bench object``, one entry a whole-world object plan);
* ``ik_times.json`` and ``ik_times_wall.json``: ``{solver: [ms, ...]}``, solvers ``closed_form``
  (this package), ``kdl`` and ``ikfast``; CPU and wall time of each solve in milliseconds
  (``bench ik``, :func:`bench_ik.write_times`).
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
    ``runs`` come from ``<name>.db`` when that OMPL database exists."""
    path = Path(folder) / f"{name}.json"
    data = json.loads(path.read_text()) if path.is_file() else None
    database = path.with_suffix(".db")
    if data is not None and database.is_file():
        from pr2_assembly.bench import ompl_db

        data["runs"] = ompl_db.load_runs(database)
    return data
