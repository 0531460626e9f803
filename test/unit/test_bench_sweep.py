"""Parallel and distributed bench sweeps give the serial sweep's plans, gathered in one database.

A tiny ``bench all`` (two worlds x one seed, main configuration) runs serially, on two local
worker processes and on a two-worker Dask ``LocalCluster``; every run's plan.json must hash the
same, and the OMPL database of each sweep must hold its runs.
"""

from __future__ import annotations

import hashlib
import os
import sqlite3
import tarfile

import pytest

from pr2_assembly.bench import bench_all, ompl_db, sweep
from pr2_assembly.model import PACKAGE_ROOT

WORLDS = PACKAGE_ROOT / "worlds"
NAMES = ["three_blocks", "stacked_blocks"]
DATA = "all-stacked_blocks-three_blocks"


def _sweep(folder, **engine) -> dict:
    options = sweep.Options(out_dir=folder / "out", data_dir=folder, **engine)
    rows, line = bench_all.run(WORLDS, range(1), 0, names=NAMES, options=options)
    plans = {
        str(p.relative_to(folder / "out")): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in (folder / "out").rglob("plan.json")
    }
    success = {(r["world"], r["success"]) for r in rows}
    return {"plans": plans, "success": success, "line": line, "db": folder / f"{DATA}.db"}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return _sweep(tmp_path_factory.mktemp("serial"), workers=1)


def test_serial_sweep_writes_a_plan_a_run_and_its_database(serial):
    assert sorted(serial["plans"]) == [f"{w}/verified_RRTConnect/seed_0/plan.json" for w in sorted(NAMES)]
    assert serial["success"] == {("stacked_blocks", "1/1"), ("three_blocks", "1/1")}
    with sqlite3.connect(serial["db"]) as db:
        rows = db.execute(
            "SELECT experiments.name, plannerConfigs.name, runs.solved, runs.plan_sha256 FROM runs"
            " JOIN experiments ON runs.experimentid = experiments.id"
            " JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id"
        ).fetchall()
    hashes = {f"{w}/verified_RRTConnect/seed_0/plan.json": h for w, _, _, h in rows}
    assert hashes == serial["plans"]
    assert {(w, c, s) for w, c, s, _ in rows} == {(w, "verified_RRTConnect", 1) for w in NAMES}
    # the last line names the sweep's time against the runs' serial sum, from the database
    runs = ompl_db.load_runs(serial["db"])
    fields = dict(f.split("=") for f in serial["line"].split() if "=" in f)
    assert fields["workers"] == "1" and fields["cpu_ratio"] == "1.00"  # one process ran every run
    assert float(fields["serial_equivalent_s"]) == pytest.approx(sum(r["wall_s"] for r in runs), abs=0.06)
    assert float(fields["cpu_s"]) == pytest.approx(sum(r["cpu_s"] for r in runs), abs=0.06)
    assert all(0 < r["cpu_s"] <= r["wall_s"] * 1.05 + 0.05 for r in runs)  # one thread's CPU at most


def test_two_worker_processes_plan_what_the_serial_sweep_plans(serial, tmp_path):
    parallel = _sweep(tmp_path, workers=2)
    assert parallel["plans"] == serial["plans"]
    assert parallel["success"] == serial["success"]
    fields = dict(f.split("=") for f in parallel["line"].split() if "=" in f)
    assert fields["workers"] == "2" and 0.5 <= float(fields["cpu_ratio"]) <= 1.0
    hosts = {r["host"] for r in ompl_db.load_runs(parallel["db"])}
    assert all(not h.endswith(f":{os.getpid()}") for h in hosts)  # ran in the worker processes


def _blas_threads(_job) -> tuple:
    from threadpoolctl import threadpool_info

    return os.environ["OPENBLAS_NUM_THREADS"], [lib["num_threads"] for lib in threadpool_info()]


def test_a_local_worker_runs_one_blas_thread():
    """Two workers on two cores: each worker's OpenBLAS must not start a thread a core."""
    before = os.environ.get("OPENBLAS_NUM_THREADS")
    found = sweep.run_sweep(_blas_threads, [0, 1], workers=2)
    assert all(env == "1" and set(threads) <= {1} for env, threads in found)
    assert os.environ.get("OPENBLAS_NUM_THREADS") == before  # this process keeps its own


def test_the_longest_runs_go_first_and_results_keep_job_order():
    expected = {"a": 1.0, "b": 30.0, "c": 5.0, "d": 30.0000001}  # b and d tie once rounded
    assert sweep.longest_first(list(expected), expected.get) == [1, 3, 2, 0]
    assert sweep.longest_first(["x", "y"], None) == [0, 1]
    assert sweep.run_sweep(str.upper, list(expected), workers=1, cost=expected.get) == ["A", "B", "C", "D"]


def test_expected_run_times_come_from_saved_sweeps(tmp_path):
    from pr2_assembly.bench import bench_data

    runs = [{"world": "table", "method": "verified", "planner": "RRTConnect", "task_s": t} for t in (2, 4, 9)]
    bench_data.save("all-table", {"runs": runs}, tmp_path)
    cost = bench_all.expected_s(tmp_path)
    assert cost((str(WORLDS / "table"), 0, "verified", "RRTConnect")) == 4.0  # its configuration
    assert cost((str(WORLDS / "table"), 0, "heuristic", "RRTConnect")) == 4.0  # its world
    parts = bench_all._parts(WORLDS / "three_blocks")
    assert (
        parts == 3
        and cost((str(WORLDS / "three_blocks"), 0, *bench_all.MAIN)) == bench_all.UNKNOWN_S_PER_PART * parts
    )


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, processes=True
    ) as local:
        yield local


def test_a_two_worker_dask_cluster_gathers_the_same_runs(serial, cluster, tmp_path):
    gathered = _sweep(tmp_path, scheduler=cluster.scheduler_address)
    assert gathered["plans"] == serial["plans"]
    assert gathered["success"] == serial["success"]
    runs = ompl_db.load_runs(gathered["db"])
    assert len(runs) == len(NAMES)
    # ran in the cluster's worker processes, from the task folders shipped with the jobs
    assert all(not r["host"].endswith(f":{os.getpid()}") for r in runs)


def test_bench_kit_with_two_seeds_on_a_local_cluster(cluster, tmp_path):
    """``bench kit --seeds 2`` on the cluster, for the kit's quickest model (the stool)."""
    options = sweep.Options(scheduler=cluster.scheduler_address, out_dir=tmp_path / "out", data_dir=tmp_path)
    rows, line = bench_all.run(
        WORLDS, range(2), 0, prefix="kit_", label="kit", names=["kit_stool"], options=options
    )
    assert line.startswith("kit: worlds=1 success=2/2")
    assert [(r["world"], r["success"]) for r in rows] == [("kit_stool", "2/2")]
    with sqlite3.connect(tmp_path / "kit-kit_stool.db") as db:
        solved = db.execute("SELECT seed, solved, max_position_error FROM runs ORDER BY seed").fetchall()
    assert [(seed, ok) for seed, ok, _ in solved] == [(0, 1), (1, 1)]
    assert all(error < 0.01 for _, _, error in solved)  # within 1 cm of the goal, as the report says
    assert len(list((tmp_path / "out").rglob("plan.json"))) == 2


def test_a_task_bundle_unpacks_to_the_same_files(tmp_path):
    task = sweep.bundle(WORLDS / "three_blocks")
    folder = sweep.unpack(task, tmp_path)
    assert sweep.unpack(task, tmp_path) == folder  # unpacked once per machine
    source = sorted(p.relative_to(WORLDS / "three_blocks") for p in (WORLDS / "three_blocks").rglob("*"))
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == source
    assert (folder / "task.yaml").read_bytes() == (WORLDS / "three_blocks" / "task.yaml").read_bytes()
    assert sweep.bundle(folder).digest == task.digest


def test_a_bundle_leaving_its_folder_is_refused(tmp_path):
    (tmp_path / "evil").write_text("x")
    archive = tmp_path / "evil.tar.gz"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(tmp_path / "evil", arcname="../evil")
    task = sweep.TaskBundle("evil", "0" * 16, archive.read_bytes())
    with pytest.raises(ValueError, match=r"refusing member '\.\./evil'"):
        sweep.unpack(task, tmp_path / "root")
    assert not [p for p in (tmp_path / "root").rglob("*") if p.is_file()]  # nothing left behind


def test_each_run_gets_its_own_ros_master_port(monkeypatch):
    monkeypatch.setenv("ROS_MASTER_URI", "http://localhost:11311")
    ports = [sweep.isolated_call(lambda _: os.environ["ROS_MASTER_URI"], None, k) for k in range(3)]
    assert ports == [f"http://localhost:{sweep.ROS_PORT_BASE + k}" for k in range(3)]
    assert os.environ["ROS_MASTER_URI"] == "http://localhost:11311"  # the caller's is back


def test_the_object_bench_on_two_workers_plans_the_serial_paths(tmp_path):
    from pr2_assembly.bench import bench_object

    (tmp_path / "worlds").mkdir()
    (tmp_path / "worlds" / "three_blocks").symlink_to(WORLDS / "three_blocks")
    lengths = {}
    for workers in (1, 2):
        options = sweep.Options(workers=workers, out_dir=tmp_path / "out", data_dir=tmp_path / str(workers))
        bench_object.run(tmp_path / "worlds", range(2), ("RRTConnect",), options=options)
        runs = ompl_db.load_runs(tmp_path / str(workers) / "object.db", bench_object.OMPL_PROPERTIES)
        lengths[workers] = sorted((r["seed"], r["success"], round(r["length_m"], 9)) for r in runs)
    assert lengths[1] == lengths[2] and [s for s, _, _ in lengths[1]] == [0, 1]
    assert all(ok for _, ok, _ in lengths[1])
