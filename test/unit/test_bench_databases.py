"""Every bench's table is drawn from the OMPL database it writes: each test runs a small bench,
opens its ``.db`` with sqlite3 and checks the database's tables against the rows."""

from __future__ import annotations

import sqlite3
import statistics

import pytest

from pr2_assembly.bench import bench_data, bench_object, bench_sim, bench_task, sweep
from pr2_assembly.model import PACKAGE_ROOT

WORLDS = PACKAGE_ROOT / "worlds"
RUNS = """SELECT experiments.name, plannerConfigs.name, runs.* FROM runs
JOIN experiments ON runs.experimentid = experiments.id
JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id"""


def _runs(database) -> list[dict]:
    with sqlite3.connect(database) as db:
        db.row_factory = sqlite3.Row
        return [dict(row) | {"world": row[0], "config": row[1]} for row in db.execute(RUNS)]


def _options(tmp_path) -> sweep.Options:
    return sweep.Options(workers=1, out_dir=tmp_path / "out", data_dir=tmp_path, command="test")


@pytest.fixture
def one_world(tmp_path):
    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "three_blocks").symlink_to(WORLDS / "three_blocks")
    return tmp_path / "worlds"


def test_the_object_table_is_the_database_s(one_world, tmp_path):
    rows, line = bench_object.run(one_world, range(2), ("RRTConnect", "RRT"), options=_options(tmp_path))
    runs = _runs(tmp_path / "object.db")
    assert {(r["world"], r["config"], r["seed"]) for r in runs} == {
        ("three_blocks", p, s) for p in ("RRTConnect", "RRT") for s in (0, 1)
    }
    for row in rows:
        mine = [r for r in runs if r["config"] == row["planner"]]
        assert row["success"] == sum(r["solved"] for r in mine) and row["runs"] == len(mine)
        assert row["median_s"] == pytest.approx(statistics.median(r["time"] for r in mine))
        assert row["checks"] == sum(r["checks"] for r in mine)
        solved = [r for r in mine if r["solved"]]
        verified = sum(r["verified_parts"] for r in solved) / sum(r["planned_parts"] for r in solved)
        assert row["arm_verified"] == pytest.approx(verified)
        assert row["extra_rotation_deg"] == pytest.approx(
            statistics.median(r["extra_rotation"] for r in solved)
        )
    assert line.startswith("object: worlds=1 success=")
    # the object figure is drawn from the database's plans too
    plans = bench_data.load("object", tmp_path)["plans"]
    assert sorted((p["planner"], p["seed"]) for p in plans) == sorted((r["config"], r["seed"]) for r in runs)


def test_the_task_table_is_the_database_s(one_world, tmp_path):
    rows, line = bench_task.run(one_world, sizes=(2,), repeats=3, options=_options(tmp_path))
    runs = _runs(tmp_path / "task.db")
    assert len(runs) == 2 * 2 * 3  # (three_blocks, shelf_n2) x both methods x 3 timed calls
    worlds = ("three_blocks", "shelf_n2")  # the sweep's order: the worlds, then the shelves
    assert [(r["world"], r["method"]) for r in rows] == [(w, m) for w in worlds for m in bench_task.METHODS]
    for row in rows:
        mine = [r for r in runs if (r["world"], r["config"]) == (row["world"], row["method"])]
        assert sorted(r["seed"] for r in mine) == [0, 1, 2]
        assert row["time_s"] == pytest.approx(statistics.median(r["time"] for r in mine))
        assert {(r["steps"], r["prepare_steps"], r["solved"]) for r in mine} == {
            (row["steps"], row["prepare"], int(row["success"]))
        }
    assert row["steps"] == 5  # shelf_n2: two sides, two inner shelves and the top board
    assert line.startswith("task: worlds=1 ok=1 ")


def test_the_sim_bench_writes_a_database_and_its_table_comes_from_it(tmp_path):
    rows, line = bench_sim.run(WORLDS / "table", plan=False, options=_options(tmp_path))
    (run,) = _runs(tmp_path / "sim.db")
    (row,) = rows
    assert (run["world"], run["config"], run["seed"]) == ("table", "synthetic", 0)
    assert run["solved"] == 1 and row["failures"] == "none"
    assert (run["sim_time"], run["time"]) == pytest.approx((row["sim_s"], row["wall_s"]))
    assert run["real_time_factor"] == pytest.approx(row["rtf"]) and row["rtf"] > 1.0
    assert run["max_tracking_error"] == pytest.approx(row["max_tracking_err_rad"])
    assert row["sim_s"] > 30.0  # 30 s of sweeps, then the settling
    assert line == f"sim: rtf={row['rtf']:.1f} max_tracking_err_rad={row['max_tracking_err_rad']:.4f}"
