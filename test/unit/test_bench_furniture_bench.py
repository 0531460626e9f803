"""bench furniture-bench's table rows and plot, from made-up runs (no pipeline run)."""

from __future__ import annotations

import math

from pr2_assembly.bench.bench_furniture_bench import _row, plot, scene_for


def _run(success: bool, message: str = "", err: float = 0.001) -> dict:
    return {"success": success, "message": message, "max_err_m": err}


def test_a_row_counts_assembled_runs_the_worst_error_and_failure_kinds():
    runs = [
        _run(True, err=0.002),
        _run(True, err=0.004),
        _run(False, "arm: no IK (part x)"),
        _run(False, "arm: y"),
    ]
    row = _row("stool", "", runs)
    assert row["task"] == "made" and (row["assembled"], row["runs"]) == (2, 4)
    assert row["worst_err_mm"] == 4.0
    assert row["failures"] == "arm x2"


def test_a_model_without_a_task_has_its_error_and_no_runs(tmp_path):
    row = _row("cabinet", "no assembly order for cabinet: door and body: along -x", [])
    assert row["task"].startswith("no: no assembly order") and row["runs"] == 0
    assert math.isnan(row["worst_err_mm"])
    assert plot([row, _row("stool", "", [_run(True)])], 1.0, tmp_path / "fb.png").stat().st_size > 1000


def test_scaled_models_go_to_the_island_table():
    assert scene_for(1.0).name == "table" and scene_for(4.0).name == "island_table"
