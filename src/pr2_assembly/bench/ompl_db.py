"""Bench runs in OMPL's benchmark format: log files, and the SQLite database Planner Arena reads.

:func:`write_logs` writes one OMPL benchmark log a (world, method + planner): the experiment is
the world, the one planner configuration is ``<method>_<planner>`` and every run of a seed is a
row with the run's stages as properties (``time`` = the pipeline's total seconds and
``solved`` = success, the two columns Planner Arena ranks by; then the stage times, path length,
validity checks, retries, errors, ...: :data:`PROPERTIES`). :func:`build_database` converts the
logs with the OMPL wheel's own ``ompl_benchmark_statistics.py``, and :func:`load_runs` reads the
runs back as the dicts the benches produced, so RESULTS.md's tables are drawn from the database.

The log format is the one ``ompl::tools::Benchmark::saveResultsToStream`` writes and
``ompl/_benchmark_statistics.py:readBenchmarkLog`` parses: values of a run are ``"; "``
separated, ``nan``/``inf``/empty become NULL.
"""

from __future__ import annotations

import datetime
import math
import os
import platform
import re
import sqlite3
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

from pr2_assembly.model import PACKAGE_ROOT

VERSION = "0.1.0"  # package.xml's version: Planner Arena shows "pr2_assembly 0.1.0"


def properties(time_key: str, *more: tuple) -> tuple:
    """(database column, SQL type, key of a bench run dict) of a bench's runs: OMPL's ``time``
    (from ``time_key``) and ``solved`` (``success``) first, then ``seed``, then ``more``."""
    return (("time", "REAL", time_key), ("solved", "BOOLEAN", "success"), ("seed", "INTEGER", "seed"), *more)


# a ``bench all`` run; ``total_s`` is computed: the sum of the stage times
PROPERTIES = properties(
    "total_s",
    ("task_time", "REAL", "task_s"),
    ("base_time", "REAL", "base_s"),
    ("object_time", "REAL", "object_s"),
    ("arm_time", "REAL", "arm_s"),
    ("sim_time", "REAL", "sim_s"),
    ("cpu_time", "REAL", "cpu_s"),
    ("wall_time", "REAL", "wall_s"),
    ("length", "REAL", "length_m"),
    ("checks", "INTEGER", "checks"),
    ("retries", "INTEGER", "retries"),
    ("error_code", "INTEGER", "error_code"),
    ("max_position_error", "REAL", "max_err_m"),
    ("max_orientation_error", "REAL", "max_err_rad"),
    ("base_moves", "INTEGER", "base_moves"),
    ("min_clearance", "REAL", "min_clearance_m"),
    ("message", "VARCHAR(512)", "message"),
    ("host", "VARCHAR(256)", "host"),
    ("plan_sha256", "VARCHAR(64)", "plan_sha256"),
)
STAGES = ("task", "base", "object", "arm", "sim")
METHODS = ("verified", "heuristic")  # task-planning methods: a configuration <method>_<planner>
OUT_DIR = PACKAGE_ROOT / "out" / "bench"


def _value(value, sql_type: str) -> str:
    """One run value as the log writes it (booleans 0/1; text without the "; " separator)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "nan" if sql_type == "REAL" else ""
    if sql_type == "BOOLEAN":
        return str(int(bool(value)))
    if sql_type.startswith("VARCHAR"):
        return re.sub(r"[;\r\n]+", ",", str(value)).strip()
    return repr(float(value)) if sql_type == "REAL" else str(int(value))


def total_s(run: dict) -> float:
    """The pipeline's total seconds of a run: the sum of its stage times."""
    return sum(run.get(f"{stage}_s") or 0.0 for stage in STAGES)


def _values(run: dict) -> dict:
    return {"total_s": total_s(run), **run}


def _run_line(run: dict, properties) -> str:
    values = _values(run)
    return "".join(_value(values.get(key), sql) + "; " for _, sql, key in properties)


def config_name(run: dict) -> str:
    """The planner configuration of a run: ``<method>_<planner>``, or the planner alone."""
    return f"{run['method']}_{run['planner']}" if run.get("method") else run["planner"]


def _log_text(world: str, runs: list[dict], setup: dict, properties) -> str:
    config, first = config_name(runs[0]), runs[0]
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S")
    common = [f"{key} = {first[key]}" for key in ("method", "planner") if first.get(key)]
    lines = [
        f"pr2_assembly version {VERSION}",
        f"Experiment {world}",
        "2 experiment properties",
        f"sweep VARCHAR(128) = {setup.get('sweep') or 'bench'}",
        f"seeds_per_world INTEGER = {len(runs)}",
        f"Running on {platform.node() or 'localhost'}",
        f"Starting at {stamp}",
        "<<<|",
        f"task folder {world}; {setup.get('description', 'the whole pipeline, in process')}",
        f"configuration {config}; {setup.get('command', '')}",
        "|>>>",
        "<<<|",
        setup.get("machine") or platform.processor() or "unknown",
        "|>>>",
        f"{min((r['seed'] for r in runs), default=0)} is the random seed",
        f"{setup.get('time_limit_s', 0.0)} seconds per run",
        "0 MB per run",
        f"{len(runs)} runs per planner",
        f"{sum(number(_values(r).get(properties[0][2])) for r in runs)} seconds spent to collect the data",
        "0 enum types",
        "1 planners",
        config,
        f"{len(common)} common properties",
        *common,
        f"{len(properties)} properties for each run",
        *(f"{name} {sql}" for name, sql, _ in properties),
        f"{len(runs)} runs",
        *(_run_line(r, properties) for r in sorted(runs, key=lambda r: r["seed"])),
        ".",
    ]
    return "\n".join(lines) + "\n"


def number(value) -> float:
    """``value`` when it is a finite number, else 0.0 (NULL, NaN and text in a sum)."""
    return value if isinstance(value, (int, float)) and math.isfinite(value) else 0.0


def write_logs(runs: list[dict], folder: Path, setup: dict, properties=PROPERTIES) -> list[Path]:
    """One OMPL benchmark log per (world, configuration) of ``runs`` into ``folder``.

    ``setup``: ``sweep`` (its name), ``command``, ``machine``, ``description`` (what a run
    does) and ``time_limit_s`` (per run); ``properties``: (column, SQL type, run key) of a run.
    """
    groups = defaultdict(list)
    for run in runs:
        groups[run["world"], config_name(run)].append(run)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for (world, config), mine in sorted(groups.items()):
        path = folder / f"{world}.{config}.log"
        path.write_text(_log_text(world, mine, setup, properties))
        paths.append(path)
    return paths


def to_database(
    runs: list[dict],
    name: str,
    options,
    properties=PROPERTIES,
    *,
    description: str = "",
    time_limit_s: float = 0.0,
    out_dir: Path | None = None,
) -> Path:
    """``runs`` as OMPL logs in ``<out_dir>/ompl_logs`` converted into ``<data_dir>/<name>.db``.

    ``options`` (:class:`sweep.Options`) gives the command, the machine, the data folder and
    the output folder (default ``out/bench/<name>``); ``description`` says what a run does,
    ``time_limit_s`` is its budget (0: none); ``properties`` as :func:`write_logs`.
    """
    setup = {"sweep": name, "command": options.command, "machine": options.machine}
    setup["time_limit_s"] = time_limit_s
    if description:
        setup["description"] = description
    out_dir = Path(out_dir or options.out_dir or OUT_DIR / name)
    logs = write_logs(runs, out_dir / "ompl_logs", setup, properties)
    return build_database(logs, Path(options.data_dir) / f"{name}.db")


def converter() -> list[str]:
    """The command of the OMPL wheel's ``ompl_benchmark_statistics.py`` under this Python."""
    return [sys.executable, "-m", "ompl.ompl_benchmark_statistics"]


def build_database(logs: list[Path], database: Path) -> Path:
    """Convert ``logs`` with OMPL's own script into ``database`` (replaced atomically)."""
    database = Path(database)
    database.parent.mkdir(parents=True, exist_ok=True)
    temp = database.with_name(f".{database.name}.{os.getpid()}.tmp")
    temp.unlink(missing_ok=True)
    try:
        done = subprocess.run(
            [*converter(), "-d", str(temp), *map(str, logs)], capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeError(f"ompl_benchmark_statistics failed on {len(logs)} logs: {last}")
        temp.chmod(0o644)
        os.replace(temp, database)
    finally:
        temp.unlink(missing_ok=True)
    return database


_QUERY = """SELECT experiments.name AS world, plannerConfigs.name AS config, runs.*
FROM runs JOIN experiments ON runs.experimentid = experiments.id
JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id"""


def load_runs(database: Path, properties=PROPERTIES) -> list[dict]:
    """The runs of ``database`` as bench run dicts (``world, seed, method, planner, success,
    task_s, ...``, NULL numbers as NaN, NULL text as "")."""
    with sqlite3.connect(f"file:{database}?mode=ro", uri=True) as connection:
        connection.row_factory = sqlite3.Row
        rows = connection.execute(_QUERY).fetchall()
    return [_run_dict(dict(row), properties) for row in rows]


def _run_dict(row: dict, properties) -> dict:
    method, _, planner = row["config"].partition("_")
    if method not in METHODS or not planner:  # a planner alone (object, msl, ik: closed_form)
        method, planner = "", row["config"]
    run = {"world": row["world"], "method": method, "planner": planner}
    for name, sql, key in properties:
        value = row.get(name)
        if sql == "BOOLEAN":
            value = bool(value)
        elif sql.startswith("VARCHAR"):
            value = "" if value is None else str(value)
        elif value is None:
            value = math.nan if sql == "REAL" else 0
        run[key] = value
    return run
