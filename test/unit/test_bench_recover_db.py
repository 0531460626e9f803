"""``bench recover``'s runs in OMPL's benchmark database (issue 28 item 3)."""

from __future__ import annotations

import sqlite3

import pytest

from pr2_assembly.bench import bench_recover, ompl_db, sweep


def _run(world: str, seed: int, kind: str, recovered: bool, replans: list) -> dict:
    return {"world": world, "seed": seed, "fault": f"{kind}@2", "kind": kind, "applied": True,
            "detected": bool(replans), "events": [], "recovered": recovered, "success": recovered,
            "replanned_s": replans, "outcome": "replanned" if replans else "", "message": "a; b",
            "cpu_s": 3.5 + seed}  # fmt: skip


def test_every_run_is_a_row_of_its_world_and_fault_kind(tmp_path):
    runs = [
        _run("table", 0, "slip", True, [0.5, 0.25]),
        _run("table", 1, "slip", False, []),
        _run("chair", 0, "push", True, [1.0]),
    ]
    options = sweep.Options(workers=1, data_dir=tmp_path, out_dir=tmp_path / "out")
    database = bench_recover.to_database(runs, "recover", options)
    assert database == tmp_path / "recover.db"
    with sqlite3.connect(database) as db:
        rows = db.execute(
            "SELECT experiments.name, plannerConfigs.name, runs.seed, runs.time, runs.solved,"
            " runs.recovered, runs.replans, runs.replanned_time, runs.fault, runs.message FROM runs"
            " JOIN experiments ON runs.experimentid = experiments.id"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id"
        ).fetchall()
    assert sorted(rows) == sorted(
        [
            ("table", "slip", 0, 3.5, 1, 1, 2, pytest.approx(0.75), "slip@2", "a, b"),
            ("table", "slip", 1, 4.5, 0, 0, 0, 0.0, "slip@2", "a, b"),
            ("chair", "push", 0, 3.5, 1, 1, 1, 1.0, "push@2", "a, b"),
        ]
    )
    back = ompl_db.load_runs(database, bench_recover.OMPL_PROPERTIES)
    assert {(r["world"], r["planner"], r["seed"], r["recovered"]) for r in back} == {
        ("table", "slip", 0, True), ("table", "slip", 1, False), ("chair", "push", 0, True)
    }  # fmt: skip
