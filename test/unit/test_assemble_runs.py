"""The assemble command as a run: its output folder (checked first, locked, written as a pair),
Ctrl-C, and the report of every attempt."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from conftest import ROOT, WORLDS, default_sigint

from pr2_assembly.cli import assemble as cli
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.pipeline import InProcessBackend, OutputFolder, Settings, assemble, backend, out_folder


def _main(out: Path, *extra: str, world: str = "three_blocks") -> int:
    return cli.main(["--task", str(WORLDS / world), "--out", str(out), *extra])


@pytest.fixture
def no_planning(monkeypatch):
    """Planning raises: a test passes only if the run stopped before any work."""

    def plan(*_args, **_kwargs):
        raise AssertionError("planning started")

    monkeypatch.setattr(backend.task_planning, "plan", plan)


@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_a_bad_out_fails_with_one_line_before_planning(tmp_path, capsys, no_planning, where):
    (tmp_path / "plain.txt").write_text("a file, not a folder")
    out = tmp_path / "plain.txt" / "out" if where == "under_a_file" else Path("/proc/pr2_assembly_out")
    code = _main(out)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"error: --out {out}: cannot write there ("), err[0]


def test_a_second_run_on_a_locked_out_is_refused(tmp_path, capsys, no_planning):
    out = tmp_path / "out"
    with OutputFolder(out):  # the first run, still going
        code = _main(out)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"--out {out}: in use by another assemble run (pid {os.getpid()}; lock .lock)" in err[0]
    assert sorted(p.name for p in out.iterdir()) == [".lock"]


def test_stale_temp_files_go_and_plan_and_report_share_a_run_id(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    stale = [".report.json.4242.tmp", ".plan.json.17.tmp", "tmpk3j_9x2a.tmp"]  # killed writers'
    for name in [*stale, "notes.tmp", "tmp.tmp"]:
        (out / name).write_text("{")
    assert _main(out, "--stop-after", "task") == 0
    names = {p.name for p in out.iterdir()}
    assert names == {".lock", "plan.json", "report.json", "notes.tmp", "tmp.tmp"}
    plan, report = (json.loads((out / f).read_text()) for f in ("plan.json", "report.json"))
    assert plan["run_id"] == report["run_id"] and str(os.getpid()) in report["run_id"]
    assert _main(out, "--stop-after", "task") == 0
    assert json.loads((out / "report.json").read_text())["run_id"] != report["run_id"]


def test_a_kill_between_the_two_writes_leaves_no_old_report(tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert _main(out, "--stop-after", "task") == 0
    write = out_folder.write_json_atomic

    def killed_at_the_report(path, data):
        if path.name == "report.json":
            raise KeyboardInterrupt  # stands in for the kill: the process ends here
        return write(path, data)

    monkeypatch.setattr(out_folder, "write_json_atomic", killed_at_the_report)
    with pytest.raises(KeyboardInterrupt):
        OutputFolder(out).__enter__().write_pair({"order": []}, {"success": True})
    assert not (out / "report.json").exists() and (out / "plan.json").exists()


# ----------------------------------------------------------------------------- every attempt


class FlakyBackend(InProcessBackend):
    """The first attempt fails: object planning after ``paths`` parts, or execution at step 2."""

    def __init__(self, task, fail: str):
        super().__init__(task)
        self.fail, self.calls, self.parts = fail, 0, []

    def plan_object_paths(self, task, steps, planner, seed, budget_s, **options):
        self.calls += 1
        result = super().plan_object_paths(task, steps, planner, seed, budget_s, **options)
        if self.fail == "object" and self.calls == 1:
            message = f"{steps[2].part}: no path (test)"
            return replace(result, success=False, message=message, error_code=ErrorCode.NO_PATH,
                           paths=result.paths[:2], failed_part=steps[2].part)  # fmt: skip
        return result

    def execute_motion(self, motion):  # called a segment at a time: the step is the part's motion
        if motion.part not in self.parts:
            self.parts.append(motion.part)
        if self.fail == "sim" and self.calls == 1 and len(self.parts) == 2:
            return False, "carry: path tolerance violated (test)", ()
        return super().execute_motion(motion)


def test_an_object_planning_failure_stays_in_the_report():
    task = load_task(WORLDS / "three_blocks")
    settings = Settings(seed=5, stop_after="arm")
    report = assemble(task, settings, FlakyBackend(task, "object"), progress=lambda _m: None)
    first, second = report.as_dict()["attempts"]
    assert report.success and report.retries == 1
    assert (first["attempt"], first["seed"], first["stage"], first["success"]) == (1, 5, "object", False)
    assert first["paths_planned"] == 2 and first["failed_part"] == "block_c"
    assert first["message"] == "planning failed (seed 5): block_c: no path (test)"
    assert first["error_code"] == ErrorCode.NO_PATH
    assert (second["seed"], second["stage"], second["success"], second["paths_planned"]) == (
        1005,
        "arm",
        True,
        3,
    )
    json.dumps(report.as_dict())  # report.json content


def test_an_execution_failure_stays_in_the_report():
    task = load_task(WORLDS / "three_blocks")
    report = assemble(task, Settings(seed=2), FlakyBackend(task, "sim"), progress=lambda _m: None)
    assert report.success, report.message
    first, second = report.attempts
    assert first["stage"] == "sim" and not first["success"] and first["motions_planned"] == 3
    assert [s["executed"] for s in first["steps"]] == [True, False, False]
    assert first["steps"][1]["message"] == "carry: path tolerance violated (test)"
    assert first["message"].startswith("out of tolerance: block_b")
    assert second["success"] and all(s["executed"] for s in second["steps"])


# ----------------------------------------------------------------------------- Ctrl-C


def _session_processes(sid: int) -> list[int]:
    """Pids of the live processes of session ``sid`` (zombies excluded)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def test_ctrl_c_stops_at_once_with_a_report_and_exit_130(tmp_path):
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_MASTER")}
    env["ROS_MASTER_URI"] = "http://localhost:1"  # no graph: the in-process backend
    command = [sys.executable, str(ROOT / "scripts" / "assemble"), "--task", str(WORLDS / "table"),
               "--out", str(out), "--no-images"]  # fmt: skip
    child = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        preexec_fn=default_sigint,  # a Ctrl-C, also when this suite runs with SIGINT ignored
    )
    try:
        for line in child.stdout:  # wait until the first step has been executed
            if line.lstrip().startswith("[") and "[1/" in line:
                break
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        code = child.wait(timeout=30)
        stopped_s = time.monotonic() - sent
    finally:
        child.kill()
    err = child.stderr.read()
    report = json.loads((out / "report.json").read_text())
    assert code == 130 and "Traceback" not in err and err.strip().splitlines()[-1].startswith("interrupted")
    assert not report["success"] and report["message"] == "interrupted"
    assert report["error_code"] == ErrorCode.INTERRUPTED
    assert report["steps"][0]["executed"] and report["attempts"][-1]["message"] == "interrupted"
    assert json.loads((out / "plan.json").read_text())["run_id"] == report["run_id"]
    assert not _session_processes(child.pid)
    print(f"stopped {stopped_s:.2f} s after SIGINT")
    assert stopped_s < 10.0, stopped_s  # a bound on hanging, not a speed target (about 0.1 s)
