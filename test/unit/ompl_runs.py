"""The runs of an OMPL benchmark database as the tests compare them (issue 28): read with
sqlite3 itself, not through the code under test (:func:`pr2_assembly.bench.ompl_db.load_runs`)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

COLUMNS = ("seed", "solved", "max_position_error")


def experiment_runs(database: Path, columns: tuple[str, ...] = COLUMNS) -> list[tuple]:
    """``(experiment name, *columns)`` of every run in ``database``, sorted by experiment, then
    by the first column."""
    picked = ", ".join(f"runs.{column}" for column in columns)
    with sqlite3.connect(database) as db:
        return db.execute(
            f"SELECT experiments.name, {picked} FROM runs"
            " JOIN experiments ON runs.experimentid = experiments.id ORDER BY 1, 2"
        ).fetchall()
