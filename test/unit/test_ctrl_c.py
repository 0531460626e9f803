"""Ctrl-C in FCL's callbacks (raised after the call, not printed and dropped), during arm planning
in a real run, and a run started with SIGINT ignored (it keeps ignoring it, as nohup asks)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import fcl
import pytest
from conftest import ROOT, WORLDS, default_sigint

from pr2_assembly.cli import assemble as cli
from pr2_assembly.model.interrupts import c_callback_call


def _managers():
    managers = []
    for _ in range(2):
        manager = fcl.DynamicAABBTreeCollisionManager()
        manager.registerObjects([fcl.CollisionObject(fcl.Box(1.0, 1.0, 1.0))])  # they overlap
        manager.setup()
        managers.append(manager)
    return managers


@pytest.mark.usefixtures("python_sigint")
def test_a_ctrl_c_in_an_fcl_callback_is_raised_after_the_call_and_not_printed(capfd):
    a, b = _managers()
    calls = []

    def pressed_in_callback(o1, o2, data):
        calls.append(True)
        signal.raise_signal(signal.SIGINT)  # Python's handler raises KeyboardInterrupt here
        return False

    with pytest.raises(KeyboardInterrupt):
        c_callback_call(a.collide, b, fcl.CollisionData(), pressed_in_callback)
    assert calls and capfd.readouterr().err == ""


@pytest.mark.usefixtures("python_sigint")
def test_without_it_python_fcl_drops_the_ctrl_c(monkeypatch):
    a, b = _managers()
    dropped = []
    monkeypatch.setattr(sys, "unraisablehook", dropped.append)  # where python-fcl reports it
    monkeypatch.setattr(sys, "excepthook", lambda *_exc: None)  # and prints its traceback

    def pressed_in_callback(o1, o2, data):
        signal.raise_signal(signal.SIGINT)
        return False

    a.collide(b, fcl.CollisionData(), pressed_in_callback)  # returns as if nothing happened
    assert [d.exc_type for d in dropped] == [KeyboardInterrupt]


def test_other_errors_in_a_callback_still_reach_the_hooks(monkeypatch):
    a, b = _managers()
    reported, printed = [], []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)
    monkeypatch.setattr(sys, "excepthook", lambda kind, *_rest: printed.append(kind))

    def broken(o1, o2, data):
        raise ValueError("a bug in the callback")

    assert c_callback_call(a.collide, b, fcl.CollisionData(), broken) is None  # not raised: FCL's way
    assert [r.exc_type for r in reported] == [ValueError] and printed == [ValueError]
    assert sys.unraisablehook == reported.append  # the hooks are back


# The assemble command with FCL's default callback wrapped: the first time it runs under the arm
# collision model (robot/arm_collision.py), it sends the process a SIGINT and notes the time, so the
# Ctrl-C lands inside an FCL callback, where a real one lands now and then.
CTRL_C_IN_A_CALLBACK = """
import os, signal, sys, time
import fcl
original, sent = fcl.defaultCollisionCallback, []

def callback(o1, o2, data):
    frame = sys._getframe(1)
    while frame is not None and not sent:
        if frame.f_code.co_filename.endswith("arm_collision.py"):
            sent.append(time.monotonic())
            open(os.environ["SENT_AT"], "w").write(repr(sent[0]))
            os.kill(os.getpid(), signal.SIGINT)
        frame = frame.f_back
    return original(o1, o2, data)

fcl.defaultCollisionCallback = callback
from pr2_assembly.cli.assemble import command
command()
"""


def _assemble(out, *extra, program=None, env=None, **popen):
    env = {k: v for k, v in {**os.environ, **(env or {})}.items() if not k.startswith("ROS_MASTER")}
    env["ROS_MASTER_URI"] = "http://localhost:1"  # no graph: the in-process backend
    program = ["-c", program] if program else [str(ROOT / "scripts" / "assemble")]
    arguments = ["--task", str(WORLDS / "table"), "--out", str(out), "--no-images", "--no-sim", *extra]
    return subprocess.Popen(
        [sys.executable, *program, *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        **popen,
    )


def _wait_for(child, start: str) -> None:
    for line in child.stdout:
        if start in line:
            return
    raise AssertionError(f"the run ended before {start!r}: {child.stderr.read()}")


def test_a_ctrl_c_in_an_fcl_callback_of_arm_planning_exits_at_once_with_one_line(tmp_path):
    out, sent_at = tmp_path / "out", tmp_path / "sent_at"
    child = _assemble(
        out, program=CTRL_C_IN_A_CALLBACK, env={"SENT_AT": str(sent_at)}, preexec_fn=default_sigint
    )
    try:
        code = child.wait(timeout=300)
        ended = time.monotonic()  # CLOCK_MONOTONIC: one clock for both processes
    finally:
        child.kill()
    err = [line for line in child.stderr.read().splitlines() if not line.startswith("WARNING ")]
    assert code == 130 and len(err) == 1 and err[0].startswith("interrupted: wrote"), err
    assert json.loads((out / "report.json").read_text())["message"] == "interrupted"
    stopped_s = ended - float(sent_at.read_text())
    print(f"stopped {stopped_s:.2f} s after SIGINT")
    assert stopped_s < 0.5, stopped_s


def test_a_run_started_with_sigint_ignored_keeps_ignoring_it(tmp_path):
    # nohup, or `cmd &` from a script: the caller asked for Ctrl-C not to stop the run
    out = tmp_path / "out"
    child = _assemble(
        out, "--stop-after", "object", preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)
    )
    try:
        _wait_for(child, "task planning")
        child.send_signal(signal.SIGINT)
        code = child.wait(timeout=120)
    finally:
        child.kill()
    assert code == 0 and json.loads((out / "report.json").read_text())["success"]


@pytest.mark.usefixtures("python_sigint")
def test_a_ctrl_c_that_numba_turned_into_a_system_error_is_a_ctrl_c(tmp_path, monkeypatch, capsys):
    # A Ctrl-C while a numba-compiled IK query ran Python code (unpickling a constant) came out
    # as "SystemError: CPUDispatcher(...) returned a result with an exception set" and exit 1.
    def numba_dropped_it(*_args, **_kwargs):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt as ctrl_c:
            raise SystemError(
                "CPUDispatcher(<function query>) returned a result with an exception set"
            ) from ctrl_c

    monkeypatch.setattr(cli, "assemble", numba_dropped_it)
    out = tmp_path / "out"
    code = cli.main(["--task", str(WORLDS / "three_blocks"), "--out", str(out), "--no-images"])
    assert code == cli.EXIT_INTERRUPTED and capsys.readouterr().err.startswith("interrupted: wrote")
    assert json.loads((out / "report.json").read_text())["message"] == "interrupted"


def test_other_system_errors_are_not_taken_for_a_ctrl_c(tmp_path, monkeypatch):
    def broken(*_args, **_kwargs):
        raise SystemError("a bug")

    monkeypatch.setattr(cli, "assemble", broken)
    with pytest.raises(SystemError, match="a bug"):
        cli.main(["--task", str(WORLDS / "three_blocks"), "--out", str(tmp_path / "out"), "--no-images"])
