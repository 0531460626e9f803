"""The assemble command and the pipeline in process: stages, report contents, exit codes, atomic files."""

from __future__ import annotations

import contextlib
import json
import signal

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.cli import assemble
from pr2_assembly.pipeline.report_io import write_json_atomic


def _run(tmp_path, *extra):
    out = tmp_path / "out"
    code = assemble.main(["--task", str(WORLDS / "three_blocks"), "--out", str(out), *extra])
    return code, out


def test_stop_after_task_writes_the_order(tmp_path):
    code, out = _run(tmp_path, "--stop-after", "task")
    report = json.loads((out / "report.json").read_text())
    plan = json.loads((out / "plan.json").read_text())
    assert code == 0 and report["success"]
    assert report["order"] == ["block_a", "block_b", "block_c"]
    assert [s["stage"] for s in plan["order"]] == ["build"] * 3
    assert plan["order"][0]["approach"] == [0.0, 0.0, -1.0]


def test_stop_after_arm_writes_paths_and_trajectories(tmp_path):
    code, out = _run(tmp_path, "--stop-after", "arm", "--seed", "4")
    plan = json.loads((out / "plan.json").read_text())
    assert code == 0
    assert [p["part"] for p in plan["paths"]] == ["block_a", "block_b", "block_c"]
    carry = next(s for s in plan["motions"][0]["segments"] if s["kind"] == "carry")
    assert len(carry["times"]) == len(carry["positions"]) >= 2
    assert np.all(np.diff(carry["times"]) > 0)
    end = plan["paths"][0]["poses"][-1]
    assert np.allclose(end[:3], plan["order"][0]["target"][:3], atol=1e-6)


def test_full_run_assembles_three_blocks_in_simulation(tmp_path, capsys):
    code, out = _run(tmp_path, "--seed", "2")
    report = json.loads((out / "report.json").read_text())
    assert code == 0 and report["success"], report["message"]
    assert {s["part"] for s in report["steps"]} == {"block_a", "block_b", "block_c"}
    for step in report["steps"]:
        assert step["planned"] and step["executed"] and not step["slipped"]
        assert step["position_error_m"] < 0.005 and step["orientation_error_rad"] < np.radians(1)
    assert all(r["success"] for r in report["final"])
    assert (
        set(report["timings_s"]) == {"task", "base", "object", "arm", "sim"}
        and report["timings_s"]["sim"] > 0
    )
    assert report["base"]["moves"] == [] and all(s["base_move"] is None for s in report["steps"])
    assert 0.0 < report["base"]["sim_min_clearance_m"] == report["base"]["planned_min_clearance_m"]
    printed = capsys.readouterr().out
    assert "[1/3] block_a" in printed and "SUCCESS" in printed
    _check_step_images(out / "images", ["start", "block_a", "block_b", "block_c"])


def _check_step_images(folder, parts):
    """Outside a ROS graph too, every step leaves a picture of the scene (issue 14 item 9)."""
    from PIL import Image

    names = [f"step_{k:02d}_{part}.png" for k, part in enumerate(parts)] + ["final.png"]
    assert sorted(p.name for p in folder.glob("*.png")) == sorted([*names, "contact_sheet.png"])
    for name in names:
        with Image.open(folder / name) as image:
            assert image.size == (1280, 800) and image.mode == "RGB", name
            pixels = np.asarray(image, dtype=float)
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200, name  # a picture, not a blank
        assert pixels.std() > 20.0, name
    with Image.open(folder / "assembly.gif") as gif:
        assert gif.n_frames == len(names)


def test_bad_task_exits_non_zero_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    code = assemble.main(["--task", str(tmp_path / "missing"), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "task folder not found" in err[0]
    assert not out.exists()


def test_unreachable_goal_fails_with_exit_1_and_a_report(tmp_path, world_copy):
    _, data, save = world_copy("three_blocks")
    data["workspace"]["upper"][0] = 2.5
    data["parts"][0]["goal"] = [2.0, 0.0, 0.625, 0.0, 0.0, 0.0]  # floats in the air 2 m away
    out = tmp_path / "out"
    code = assemble.main(["--task", str(save()), "--out", str(out), "--attempts", "1"])
    report = json.loads((out / "report.json").read_text())
    assert code == 1 and not report["success"]
    assert report["message"].startswith(("task planning", "planning failed"))


def test_atomic_write_keeps_the_old_file_when_serialisation_fails(tmp_path):
    target = tmp_path / "report.json"
    write_json_atomic(target, {"ok": True})

    class Unserialisable:
        def __str__(self):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        write_json_atomic(target, {"bad": Unserialisable()})
    assert json.loads(target.read_text()) == {"ok": True}
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--position-tolerance", "nan"),
        ("--orientation-tolerance", "-1"),
        ("--attempts", "0"),
        ("--task-budget", "0"),
        ("--object-budget", "inf"),
    ],
)
def test_bad_options_exit_2_naming_the_option(tmp_path, capsys, flag, value):
    code, out = _run(tmp_path, flag, value)
    assert code == 2 and flag in capsys.readouterr().err and not out.exists()


@pytest.mark.usefixtures("python_sigint")
def test_a_ctrl_c_dropped_by_a_callback_stops_the_run_at_the_next_message(tmp_path, monkeypatch):
    # Code run from C (a PyODE or FCL callback, a finalizer) prints and drops a KeyboardInterrupt
    # raised in it: the run went on and exited 0. The next progress message raises it again.
    went_on = []

    def dropped_ctrl_c(task, settings, backend, progress, report, **_kw):
        with contextlib.suppress(KeyboardInterrupt):  # as a C callback drops it
            signal.raise_signal(signal.SIGINT)  # the handler raises KeyboardInterrupt here
        progress("[1/3] block_a: executed")
        went_on.append(True)
        return report

    monkeypatch.setattr(assemble, "assemble", dropped_ctrl_c)
    code, out = _run(tmp_path, "--no-images")
    report = json.loads((out / "report.json").read_text())
    assert code == assemble.EXIT_INTERRUPTED and not went_on
    assert report["message"] == "interrupted" and not report["success"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's again


def test_plan_dict_of_a_run_interrupted_before_it_planned_anything():
    from pr2_assembly.pipeline import AssemblyReport, plan_dict

    empty = {"order": [], "paths": [], "motions": []}
    assert plan_dict(AssemblyReport(task="three_blocks", seed=0)) == empty  # no task plan yet
    assert plan_dict(None) == empty  # no report yet
