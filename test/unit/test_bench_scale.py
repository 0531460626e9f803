"""``bench scale``: the assembled tables it hands to make_task, its database, and the growth it reports
(its shelves: ``test_scale_shelves.py``)."""

from __future__ import annotations

import math
import sqlite3

import numpy as np
import pytest

from pr2_assembly.authoring.assembled_source import read_source
from pr2_assembly.bench import bench_scale, sweep


@pytest.mark.parametrize(("power", "expected"), [(1.0, 1.0), (2.0, 2.0), (0.5, 0.5)])
def test_the_growth_exponent_is_the_log_log_slope(power, expected):
    parts = [6, 8, 12, 20, 36]
    assert bench_scale.growth_exponent(parts, [0.3 * p**power for p in parts]) == pytest.approx(expected)


def test_a_stage_that_never_ran_has_no_exponent():
    assert math.isnan(bench_scale.growth_exponent([6, 8], [math.nan, math.nan]))


def test_the_scale_line_names_every_size_and_stage(tmp_path, monkeypatch):
    def fake(job):  # the stages' seconds of a linear pipeline: 1 s a part each
        kind, n, seed = job
        parts = bench_scale.ASSEMBLIES[kind][1](n)
        return {"kind": kind, "n": n, "parts": parts, "seed": seed, "success": True, "message": "",
                **{f"{s}_s": float(parts) for s in bench_scale.STAGES},
                **{f"{s}_cpu_s": 0.5 * parts for s in bench_scale.CPU_STAGES}}  # fmt: skip

    monkeypatch.setattr(bench_scale, "run_size", fake)
    options = sweep.Options(workers=1, data_dir=tmp_path, out_dir=tmp_path / "out")
    rows, line = bench_scale.run((2, 4), options=options)
    shelf, table = line.removeprefix("scale: ").split("; ")
    assert shelf.startswith("shelf: n=2,4 make_task_s_per_part=1.00,1.00 task_s_per_part=1.00,1.00")
    assert table.startswith("table: n=2,4 make_task_s_per_part=1.00,1.00")
    assert "base_s_per_part=1.00,1.00" in shelf and "exponent make_task=1.00" in table
    assert "cpu make_task_cpu_s_per_part=0.50,0.50 task_cpu_s_per_part=0.50,0.50" in shelf
    assert "base_cpu_s_per_part=0.50,0.50" in table and "cpu_exponent make_task=1.00" in table
    assert rows[0]["base_cpu_s_per_part"] == pytest.approx(0.5)  # read back from the database
    assert [(r["kind"], r["N"]) for r in rows] == [("shelf", 2), ("shelf", 4), ("table", 2), ("table", 4)]
    assert (tmp_path / "scale.json").is_file()


@pytest.mark.parametrize("n", [2, 5, 32])
def test_a_table_of_n_parts_has_its_legs_under_the_top(tmp_path, n):
    parts = {p.name: p for p in read_source(bench_scale.write_table(n, tmp_path))}
    assert len(parts) == n and "top" in parts
    top = parts.pop("top").world_mesh(np.eye(4)).bounds
    centres = []
    for leg in parts.values():
        low, high = leg.world_mesh(np.eye(4)).bounds
        assert high[2] == pytest.approx(top[0][2]) and low[2] == pytest.approx(0.0)  # touches, no overlap
        assert np.all(low[:2] >= top[0][:2]) and np.all(high[:2] <= top[1][:2])  # under the top
        centres.append((low + high)[:2] / 2)
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(centres) for b in centres[i + 1 :]]
    assert min(gaps, default=1.0) > bench_scale.TABLE_LEG_M[0]  # legs never overlap each other


def test_the_scale_database_holds_one_run_a_kind_and_size(tmp_path, monkeypatch):
    def fake(job):  # shelf N=4: make_task failed, its stages never ran
        kind, n, seed = job
        failed = kind == "shelf" and n == 4
        seconds = {
            f"{s}_s": (math.nan if failed and s != "make_task" else 0.5 * n) for s in bench_scale.STAGES
        }
        message = "make_task: no; reach" if failed else "planned"
        parts = bench_scale.ASSEMBLIES[kind][1](n)
        return {
            "kind": kind,
            "n": n,
            "parts": parts,
            "seed": seed,
            "success": not failed,
            "message": message,
            **seconds,
        }

    monkeypatch.setattr(bench_scale, "run_size", fake)
    options = sweep.Options(workers=1, data_dir=tmp_path, out_dir=tmp_path / "out")
    rows, _ = bench_scale.run((2, 4), options=options)
    with sqlite3.connect(tmp_path / "scale.db") as db:
        stored = db.execute(
            "SELECT experiments.name, plannerConfigs.name, runs.time, runs.solved, runs.parts,"
            " runs.make_task_time, runs.base_time, runs.message FROM runs"
            " JOIN experiments ON runs.experimentid = experiments.id"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id"
        ).fetchall()
    by_world = {row[0]: row[1:] for row in stored}
    assert set(by_world) == {"shelf_n2", "shelf_n4", "table_n2", "table_n4"}
    assert {row[0] for row in by_world.values()} == {"verified_RRTConnect"}
    assert by_world["table_n4"][1:5] == (pytest.approx(10.0), 1, 4, pytest.approx(2.0))  # 5 stages x 2 s
    assert by_world["shelf_n4"][1:] == (
        pytest.approx(2.0),
        0,
        8,
        pytest.approx(2.0),
        None,
        "make_task: no, reach",
    )
    # the table is drawn from the database, in the sweep's order
    assert [(r["kind"], r["N"], r["success"]) for r in rows] == [
        ("shelf", 2, True), ("shelf", 4, False), ("table", 2, True), ("table", 4, True)
    ]  # fmt: skip
    assert rows[3]["base_s_per_part"] == pytest.approx(0.5) and math.isnan(rows[1]["base_s_per_part"])
