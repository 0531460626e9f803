"""`bench ik`: the IKFast baseline's frames and sweep, the protocol's outputs (no speed targets)."""

from __future__ import annotations

import json
import re
import sqlite3

import numpy as np
import pr2_ikfast as ikfast  # a hard import: make setup installs it (requirements.txt)
import pr2_ikfast.ikLeft
import pr2_ikfast.ikRight
import pytest

from pr2_assembly.bench import bench_ik, sweep
from pr2_assembly.robot.kinematics import ArmKinematics


@pytest.fixture(scope="module", params=("right", "left"))
def arm(request):
    return ArmKinematics(request.param)


def test_ikfast_fk_is_ours_moved_to_base_link(arm):
    """IKFast's chain is base_link -> tool with the torso as joint 0: FK differs by the torso."""
    from pr2_assembly.bench.ik_baselines import IkFastSolver

    fk = ikfast.ikRight.rightFK if arm.side == "right" else ikfast.ikLeft.leftFK
    solver = IkFastSolver(arm, torso_height=0.2)
    assert solver.torso_offset == pytest.approx([-0.05, 0.0, 0.739675 + 0.2])
    for q in bench_ik.sample_targets_q(arm, 5, seed=4):
        position, rotation = fk([0.2, *q.tolist()])
        ours = arm.fk(q)
        assert np.array(position) == pytest.approx(ours[:3, 3] + solver.torso_offset, abs=1e-9)
        assert np.array(rotation) == pytest.approx(ours[:3, :3], abs=1e-9)


def test_ikfast_sweep_solves_inside_the_limits(arm):
    from pr2_assembly.bench.ik_baselines import IkFastSolver

    solver = IkFastSolver(arm, torso_height=0.3)
    targets = bench_ik.sample_targets(arm, 40, seed=9)
    answers = [solver.solve(t, arm.mid) for t in targets]
    assert sum(q is not None for q in answers) >= 38
    assert bench_ik.correct(arm, answers, targets, check_limits=True).sum() == sum(
        q is not None for q in answers
    )


def test_benchmark_reports_three_solvers_and_writes_raw_times(tmp_path):
    result = bench_ik.run_ik_benchmark(n=30, seed=1)
    line = bench_ik.format_ik_line(result)
    fields = ("mean_ms", "kdl_rate", "kdl_mean_ms", "ikfast_rate", "ikfast_mean_ms")
    pattern = r"ik: n=30 rate=(\S+) " + " ".join(rf"{f}=\S+" for f in fields)
    match = re.fullmatch(pattern, line)
    assert match and float(match.group(1)) == 1.0
    rows = bench_ik.summary_rows(result)
    assert [r["solver"] for r in rows] == list(bench_ik.SOLVERS)
    assert all(r["cpu_mean_ms"] > 0 and 0 <= r["rate"] <= 1 for r in rows)
    cpu_path, wall_path = bench_ik.write_times(result, tmp_path)
    cpu = json.loads(cpu_path.read_text())
    assert sorted(cpu) == sorted(bench_ik.SOLVERS) and all(len(v) == 30 for v in cpu.values())
    assert len(json.loads(wall_path.read_text())["kdl"]) == 30
    options = sweep.Options(out_dir=tmp_path / "out", data_dir=tmp_path, machine="test")
    database = bench_ik.write_database(result, options)
    assert database == tmp_path / "ik.db" and len(list((tmp_path / "out" / "ompl_logs").glob("*.log"))) == 3
    with sqlite3.connect(database) as db:
        per_solver = dict(db.execute(
            "SELECT plannerConfigs.name, AVG(runs.solved) FROM runs"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id GROUP BY plannerConfigs.name"
        ).fetchall())  # fmt: skip
    assert per_solver == pytest.approx({r["solver"]: r["rate"] for r in rows})  # OMPL's rate is the bench's


def test_cpu_cap_not_wall_cap_decides_a_miss(arm, monkeypatch):
    """A solve descheduled past 5 ms of wall time still counts; one that computes 5 ms does not."""
    targets = bench_ik.sample_targets(arm, 3, seed=2)
    wall = np.array([0.010, 0.001, 0.006])
    cpu = np.array([0.001, 0.001, 0.006])
    answers = [arm.ik(t).q for t in targets]
    monkeypatch.setattr(bench_ik, "time_solves", lambda *_: (answers, wall, cpu))
    found = bench_ik.score(arm, None, targets, check_limits=True)
    assert found["rate"] == pytest.approx(2 / 3) and found["rate_wall"] == pytest.approx(1 / 3)
    assert found["cpu_ms"] == pytest.approx([1.0, 1.0, 6.0])
