"""bench furniture-bench's table rows and plot, from made-up runs (no pipeline run)."""

from __future__ import annotations

import math

import pytest
from ompl_runs import experiment_runs

from pr2_assembly.bench import bench_furniture_bench, sweep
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


def test_budgets_spent_on_busy_cores_are_counted_apart():
    busy = "planning failed (seed 6): leg4: the time budget of 8.00 s was spent before step 3/4"
    runs = [
        _run(False, busy + " (busy cores: this process had 1.9 s of CPU in those 8.1 s)"),
        _run(False, busy),
    ]
    assert _row("stool", "", runs)["failures"] == "planning failed (busy cores) x1; planning failed x1"


def test_a_model_without_a_task_has_its_error_and_no_runs(tmp_path):
    row = _row("cabinet", "no assembly order for cabinet: door and body: along -x", [])
    assert row["task"].startswith("no: no assembly order") and row["runs"] == 0
    assert math.isnan(row["worst_err_mm"])
    assert plot([row, _row("stool", "", [_run(True)])], 1.0, tmp_path / "fb.png").stat().st_size > 1000


def test_scaled_models_go_to_the_island_table():
    assert scene_for(1.0).name == "table" and scene_for(4.0).name == "island_table"


def fake_run(job):
    """A pipeline run faked (module level: a forked worker gets it by name)."""
    folder, seed, method, planner = job
    ok = not (folder.endswith("desk") and seed == 1)
    message = "" if ok else "arm: no IK (part leg)"
    run = {"world": f"fb_{folder.rsplit('/', 1)[-1]}", "seed": seed, "method": method, "planner": planner}
    return run | {"success": ok, "message": message, "max_err_m": 0.002 + seed / 1000, "plan": {"x": 1}}


def _fake_sweep(monkeypatch):
    """make_task and the pipeline faked: stool and desk made, every other model not; desk's
    seed 1 fails."""
    monkeypatch.setattr(
        bench_furniture_bench, "_make", lambda m, _s, _o, _scene: "" if m in ("stool", "desk") else "no"
    )
    monkeypatch.setattr(bench_furniture_bench, "run_one", fake_run)
    monkeypatch.setattr(bench_furniture_bench, "plot", lambda rows, scale, path: None)


@pytest.mark.parametrize("workers", [1, 2])
def test_the_rows_of_made_tasks_come_from_the_database(tmp_path, monkeypatch, workers):
    """The same rows and runs whether the sweep runs serially or on two forked workers."""
    _fake_sweep(monkeypatch)
    options = sweep.Options(workers=workers, out_dir=tmp_path / "out", data_dir=tmp_path)
    rows, line = bench_furniture_bench.run(range(2), options=options)
    assert experiment_runs(tmp_path / "furniture_bench.db") == [
        ("fb_desk", 0, 1, 0.002),
        ("fb_desk", 1, 0, 0.003),
        ("fb_stool", 0, 1, 0.002),
        ("fb_stool", 1, 1, 0.003),
    ]
    by_model = {r["model"]: r for r in rows}
    assert (by_model["desk"]["assembled"], by_model["desk"]["failures"]) == (1, "arm x1")
    assert by_model["desk"]["worst_err_mm"] == 2.0  # of the assembled run only
    assert (by_model["stool"]["assembled"], by_model["stool"]["worst_err_mm"]) == (2, 3.0)
    assert all(r["task"] == "no: no" for m, r in by_model.items() if m not in ("stool", "desk"))
    assert line.startswith(f"furniture_bench: models={len(rows)} tasks=2 assembled_runs=3/4")


def test_a_task_made_comes_back_as_a_bundle_and_its_folder_is_gone(tmp_path, monkeypatch):
    """make_task runs where the sweep sends it (maybe another machine): the folder it wrote
    comes back packed, whole (what a partial log saves), the temporary folder is removed, and a
    model without a task ships nothing."""
    written = []

    def fake_make(model, _scale, out, scene):
        written.append(out)
        assert (scene / "task.yaml").read_bytes() == (scene_for(1.0) / "task.yaml").read_bytes()
        if model == "stool":
            out.mkdir(parents=True)
            (out / "task.yaml").write_text("name: fb_stool\n")
            return ""
        return "no assembly order"

    monkeypatch.setattr(bench_furniture_bench, "_make", fake_make)
    inputs = (sweep.bundle(scene_for(1.0)), {"furniture_bench": "0123"})  # the scene, shipped
    error, task = bench_furniture_bench.make_one(("stool", 1.0, *inputs))
    assert error == "" and isinstance(task, sweep.TaskBundle) and task.name == "stool"
    assert (sweep.unpack(task, tmp_path / "unpacked") / "task.yaml").read_text() == "name: fb_stool\n"
    assert bench_furniture_bench.make_one(("desk", 1.0, *inputs)) == ("no assembly order", None)
    assert [out.name for out in written] == ["stool", "desk"] and not written[0].parent.exists()
