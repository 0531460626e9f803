"""Bench runs -> OMPL benchmark logs -> the OMPL wheel's converter -> an SQLite database.

The runs are shaped like ``bench all``'s (no pipeline is run); the database is written by
``ompl/ompl_benchmark_statistics.py`` itself and read back with sqlite3.
"""

from __future__ import annotations

import math
import sqlite3

import numpy as np
import pytest

from pr2_assembly.bench import bench_data, ompl_db

CONFIGS = (("verified", "RRTConnect"), ("verified", "RRT"), ("heuristic", "RRTConnect"))


def _runs() -> list[dict]:
    rng = np.random.default_rng(3)
    runs = []
    for world in ("table", "bookshelf"):
        for method, planner in CONFIGS:
            for seed in range(4):
                failed = world == "bookshelf" and planner == "RRT" and seed == 1
                message = "object planning: timeout; part shelf_1\n" if failed else ""
                stages = {f"{s}_s": round(float(rng.uniform(0.01, 5.0)), 6) for s in ompl_db.STAGES}
                runs.append({
                    "world": world, "seed": seed, "method": method, "planner": planner,
                    "success": not failed, "message": message, "error_code": -3 if failed else 0,
                    "retries": seed % 2, "max_err_m": math.nan if failed else 4e-4,
                    "max_err_rad": 2e-4, "base_moves": 2, "min_clearance_m": 0.02, "length_m": 1.5 + seed,
                    "checks": 1000 + seed, "cpu_s": 2.5, "host": "node-a:12", "plan_sha256": f"{seed:064x}",
                    **stages,
                })  # fmt: skip
    return runs


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ompl")
    setup = {"sweep": "all", "command": "bench all --seeds 4", "machine": "2 cores", "time_limit_s": 0.0}
    logs = ompl_db.write_logs(_runs(), folder / "logs", setup)
    assert len(logs) == 2 * len(CONFIGS)  # one experiment a world and configuration
    return ompl_db.build_database(logs, folder / "all.db")


def test_the_database_has_an_experiment_a_world_and_planner(database):
    with sqlite3.connect(database) as db:
        experiments = db.execute(
            "SELECT experiments.name, plannerConfigs.name, COUNT(*), runcount, version"
            " FROM runs JOIN experiments ON runs.experimentid = experiments.id"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id GROUP BY runs.experimentid"
        ).fetchall()
    worlds = ("table", "bookshelf")
    expected = {(w, f"{m}_{p}", 4, 4, "pr2_assembly 0.1.0") for w in worlds for m, p in CONFIGS}
    assert set(experiments) == expected


def test_its_runs_are_the_bench_runs(database):
    runs = {(r["world"], r["method"], r["planner"], r["seed"]): r for r in _runs()}
    with sqlite3.connect(database) as db:
        db.row_factory = sqlite3.Row
        rows = db.execute(
            "SELECT experiments.name AS world, plannerConfigs.name AS config, runs.* FROM runs"
            " JOIN experiments ON runs.experimentid = experiments.id"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id"
        ).fetchall()
    assert len(rows) == len(runs)
    for row in rows:
        run = runs[(row["world"], *row["config"].split("_", 1), row["seed"])]
        assert row["solved"] == int(run["success"])
        assert row["time"] == pytest.approx(ompl_db.total_s(run), abs=1e-9)
        assert (row["task_time"], row["sim_time"]) == pytest.approx((run["task_s"], run["sim_s"]))
        assert (row["length"], row["checks"]) == (run["length_m"], run["checks"])
        assert row["retries"] == run["retries"]
        assert row["error_code"] == run["error_code"]
        assert row["max_position_error"] == (None if run["success"] is False else run["max_err_m"])
        assert ";" not in (row["message"] or "")  # the log's value separator never leaks in


def test_planner_arena_views_rank_the_configurations(database):
    with sqlite3.connect(database) as db:
        best = db.execute("SELECT plannerid, avg_solved FROM bestPlannerConfigs").fetchall()
    assert len(best) == len(CONFIGS)
    assert sorted(solved for _, solved in best) == pytest.approx([7 / 8, 1.0, 1.0])


def test_the_runs_load_back_as_bench_runs(database, tmp_path):
    back = ompl_db.load_runs(database)
    by_key = {(r["world"], r["method"], r["planner"], r["seed"]): r for r in back}
    for run in _runs():
        loaded = by_key[(run["world"], run["method"], run["planner"], run["seed"])]
        assert loaded["success"] is run["success"]
        assert loaded["plan_sha256"] == run["plan_sha256"] and loaded["host"] == run["host"]
        assert math.isnan(loaded["max_err_m"]) == math.isnan(run["max_err_m"])
    # bench_data.load draws the runs of a data set from its database when there is one
    bench_data.save("all", {"seeds": 4, "runs": []}, tmp_path)
    (tmp_path / "all.db").write_bytes(database.read_bytes())
    assert len(bench_data.load("all", tmp_path)["runs"]) == len(back)


def test_a_log_the_converter_rejects_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.log"
    bad.write_text("not an OMPL log\n")
    with pytest.raises(RuntimeError, match="ompl_benchmark_statistics failed on 1 logs"):
        ompl_db.build_database([bad], tmp_path / "bad.db")
    assert not list(tmp_path.glob("*.db")) and not list(tmp_path.glob(".*.tmp"))


def test_bench_msl_writes_both_planners_of_every_seed(tmp_path, monkeypatch):
    from pr2_assembly import scenes
    from pr2_assembly.bench import bench_msl, sweep

    def fake(job):  # (project run, (reference ok, s)): the planners themselves are not run
        _folder, seed, _budget = job
        project = {"ok": True, "s": 0.5 + seed, "search_s": 0.4 + seed, "smooth_s": 0.1, "clearance": 0.01}
        project |= {"margin": 0.0, "over_budget": False, "message": ""}
        return project, (seed != 1, 2.0)

    monkeypatch.setattr(bench_msl, "run_seed", fake)
    name = sorted(scenes.MSL_PROBLEMS)[0]
    options = sweep.Options(workers=1, out_dir=tmp_path / "out", data_dir=tmp_path)
    rows, _line = bench_msl.run(range(3), 1.0, (name,), options=options)
    with sqlite3.connect(tmp_path / "msl.db") as db:
        runs = db.execute(
            "SELECT plannerConfigs.name, runs.seed, runs.solved, runs.time FROM runs"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY 1, 2"
        ).fetchall()
    project = [("project", s, 1, 0.5 + s) for s in range(3)]
    assert runs == project + [("reference", s, int(s != 1), 2.0) for s in range(3)]
    assert (rows[0]["project_success"], rows[0]["reference_success"]) == (3, 2)
    # the row is drawn from the database: medians of its solved runs
    assert (rows[0]["project_median_s"], rows[0]["reference_median_s"]) == pytest.approx((1.5, 2.0))
    assert rows[0]["ratio"] == pytest.approx(0.75) and rows[0]["search_ratio"] == pytest.approx(0.7)


def test_ompl_tooling_reopens_the_database(database, tmp_path):
    """The converter's other modes (views again, MySQL dump for Planner Arena's server) run on it."""
    import shutil
    import subprocess

    copy = shutil.copy(database, tmp_path / "all.db")
    done = subprocess.run([*ompl_db.converter(), "-d", str(copy), "-v", "-m"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    dump = (tmp_path / "all.mysql").read_text()
    assert "CREATE TABLE IF NOT EXISTS runs" in dump and dump.count("INSERT INTO runs") == len(_runs())
