"""The partial log's review fixes (issue 28): one sweep a file (a lock), saved runs never
dropped unasked, keys that do not depend on the current or install folder, a stop that ends
the pool even while it starts, and the bench command's lines when it is stopped.

Runs are faked (no pipeline), as in test_sweep_resume.py.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import ClassVar

import pytest

from pr2_assembly.bench import partial as partial_module
from pr2_assembly.bench import run_keys, stopping, sweep
from pr2_assembly.bench.partial import BusyError, OtherSweepError, PartialLog, PartialLogError, read_records
from pr2_assembly.cli import bench as bench_cli
from pr2_assembly.model import PACKAGE_ROOT

ARGS = {"which": "fake", "seeds": 3}


def _log_with(path, runs: dict, **versions) -> str:
    """A partial log of ARGS holding ``runs`` (``{job key: result}``), closed; its sweep key."""
    with PartialLog.open(path, ARGS, resume=False, fresh=True, **versions)[0] as log:
        for key, result in runs.items():
            log.append("fake", key, result)
        return log.sweep


def test_a_second_sweep_of_the_same_file_is_refused_and_the_first_keeps_every_run(tmp_path):
    path = tmp_path / "fake.partial.jsonl"
    first, _ = PartialLog.open(path, ARGS, resume=False)
    first.append("fake", "a", 1)
    for resume, fresh in ((False, False), (True, False), (False, True)):
        with pytest.raises(BusyError, match=rf"{path} is in use by another running sweep.*own --out FOLDER"):
            PartialLog.open(path, ARGS, resume=resume, fresh=fresh)
    first.append("fake", "b", 2)  # its file is still there, not emptied by the refused one
    assert [(r["job"], r["result"]) for r in read_records(path)[0][1:]] == [("a", 1), ("b", 2)]
    first.remove()
    assert not path.exists()
    with PartialLog.open(path, ARGS, resume=True)[0] as second:  # free once the first has ended
        assert second.saved == {} and len(read_records(path)[0]) == 1


def test_a_forked_child_outliving_its_sweep_does_not_keep_the_lock(tmp_path):
    """A flock belongs to the open file every fork shares: a worker (or its CoACD child) left
    alive after a stopped sweep kept it, and the printed ``--resume`` was refused as busy."""
    path = tmp_path / "fake.partial.jsonl"
    log, _ = PartialLog.open(path, ARGS, resume=False)
    log.append("fake", "a", 1)
    child = os.fork()
    if child == 0:  # the child lives on after the sweep has closed its log
        time.sleep(3.0)
        os._exit(0)
    try:
        log.close()
        with PartialLog.open(path, ARGS, resume=True)[0] as resumed:  # not BusyError
            assert resumed.saved == {("fake", "a"): 1}
    finally:
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)


def test_a_record_whose_pickle_cannot_load_runs_again(tmp_path):
    path = tmp_path / "fake.partial.jsonl"
    _log_with(path, {"a": (1, 2), "b": (3, 4)})
    lines = path.read_bytes().splitlines()
    record = json.loads(lines[1])
    record["pickle"] = "gP8u"  # base64 of an unsupported pickle protocol (255)
    path.write_bytes(b"\n".join([lines[0], json.dumps(record).encode(), lines[2]]) + b"\n")
    with PartialLog.open(path, ARGS, resume=True)[0] as resumed:
        assert resumed.saved == {("fake", "b"): (3, 4)}


def test_a_file_removed_while_a_sweep_waited_for_its_lock_is_made_again(tmp_path, monkeypatch):
    """The first sweep ends (removes its file) between the second's open and its lock: the
    second's lock is then on a file with no name, so it opens the path again."""
    path = tmp_path / "fake.partial.jsonl"
    first, _ = PartialLog.open(path, ARGS, resume=False)
    real_flock = partial_module.fcntl.flock

    def first_ends_meanwhile(fd, operation):
        if first.fd >= 0:
            first.remove()
        return real_flock(fd, operation)

    monkeypatch.setattr(partial_module.fcntl, "flock", first_ends_meanwhile)
    with PartialLog.open(path, ARGS, resume=False)[0] as second:
        second.append("fake", "a", 1)
        assert [r["job"] for r in read_records(path)[0][1:]] == ["a"]  # on the file that has the name
        monkeypatch.setattr(partial_module.fcntl, "flock", real_flock)
        with pytest.raises(BusyError):
            PartialLog.open(path, ARGS, resume=True)


def _sweeping_bench(job_fn, jobs):
    def bench(args):
        results = sweep.run_sweep(job_fn, jobs, **bench_cli._options(args).engine(), desc="fake")
        return [{"runs": len(results)}], f"fake: runs={len(results)}"

    return bench


def test_the_bench_command_refuses_a_busy_partial_log_and_runs_with_its_own_out(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(bench_cli, "DATA", tmp_path / "data")
    monkeypatch.setitem(bench_cli.BENCHES, "task", _sweeping_bench(str.upper, ["a", "b"]))
    busy = tmp_path / "data" / "task.partial.jsonl"
    with PartialLog.open(busy, {"other": 1}, resume=False)[0] as running:
        running.append("fake", "x", "X")
        held = busy.read_bytes()
        assert bench_cli.main(["task", "--no-write", "--workers", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [
            f"bench: {busy} is in use by another running sweep of this bench: wait for it to "
            "end, or give this one its own --out FOLDER (its partial log then goes there)"
        ]
        out = tmp_path / "other"
        assert bench_cli.main(["task", "--no-write", "--workers", "1", "--out", str(out)]) == 0
        assert "fake: runs=2" in capsys.readouterr().out
        assert busy.read_bytes() == held and not (out / "task.partial.jsonl").exists()


def test_saved_runs_are_dropped_only_with_fresh(tmp_path):
    path = tmp_path / "fake.partial.jsonl"
    _log_with(path, {"a": 1})
    saved = path.read_bytes()
    with pytest.raises(
        PartialLogError, match="holds 1 saved runs of this sweep: the same command with --resume"
    ):
        PartialLog.open(path, ARGS, resume=False)
    assert path.read_bytes() == saved
    log, note = PartialLog.open(path, ARGS, resume=False, fresh=True)
    with log:
        assert note == f"{path} started again: its 1 saved runs are dropped (--fresh)"
        assert len(read_records(path)[0]) == 1
    with pytest.raises(SystemExit) as error:  # one or the other
        bench_cli.parser().parse_args(["task", "--resume", "--fresh"])
    assert error.value.code == 2


def test_a_damaged_header_is_refused_in_one_line_and_odd_lines_are_skipped(tmp_path):
    path = tmp_path / "fake.partial.jsonl"
    key = _log_with(path, {"a": 1})
    odd = [b"[1, 2]", b'"text"', b"7", json.dumps({"sweep": key}).encode(), b"not json"]
    with open(path, "ab") as log:
        log.write(b"\n".join(odd) + b"\n")
    with PartialLog.open(path, ARGS, resume=True)[0] as log:  # no AttributeError, no KeyError
        assert log.saved == {("fake", "a"): 1}
    runs = path.read_bytes().split(b"\n", 1)[1]
    for header in (b"garbage", b"[1]", b'{"partial": 1}'):
        path.write_bytes(header + b"\n" + runs)
        with pytest.raises(PartialLogError, match=r"line 1 is not a partial log's header \(damaged\?\)"):
            PartialLog.open(path, ARGS, resume=True)
    with PartialLog.open(path, ARGS, resume=False, fresh=True)[0]:  # asked: dropped
        assert len(read_records(path)[0]) == 1


def test_runs_of_other_libraries_are_not_reused(tmp_path):
    path = tmp_path / "fake.partial.jsonl"
    _log_with(path, {"a": 1}, libraries={"numpy": "1.0"})
    with pytest.raises(OtherSweepError, match=r"the libraries differ: numpy='1\.0' there, '2\.0' here"):
        PartialLog.open(path, ARGS, resume=True, libraries={"numpy": "2.0"})
    import numpy

    versions = run_keys.library_versions()
    assert versions["numpy"] == numpy.__version__ and len(versions["ode"] or "0" * 16) == 16


def test_a_job_keys_the_same_from_any_current_folder(tmp_path, monkeypatch):
    """A relative string is a value (``bench scale``'s kind ``table``), not a folder to hash."""
    keys = []
    for where in (PACKAGE_ROOT / "worlds", PACKAGE_ROOT, tmp_path):
        monkeypatch.chdir(where)
        keys.append((run_keys.job_key(("table", 4, 0)), run_keys.job_key(("worlds/table", 0))))
    assert keys == [('["table", 4, 0]', '["worlds/table", 0]')] * 3
    table = run_keys.job_key((str(PACKAGE_ROOT / "worlds" / "table"), 0))
    assert json.loads(table)[0] == {
        "task": "table",
        "digest": run_keys.folder_digest(PACKAGE_ROOT / "worlds" / "table"),
    }


def test_the_code_digest_is_the_same_installed_and_fails_on_no_source(tmp_path):
    (package,) = [f for f in run_keys.package_folders() if (f / "bench").is_dir()]  # not catkin's stub
    installed = tmp_path / "site-packages" / "pr2_assembly"
    shutil.copytree(package, installed, ignore=shutil.ignore_patterns("__pycache__"))
    assert run_keys.code_digest((installed,)) == run_keys.code_digest((package,))
    with open(installed / "bench" / "sweep.py", "a") as edited:
        edited.write("# edited\n")
    assert run_keys.code_digest((installed,)) != run_keys.code_digest((package,))
    with pytest.raises(RuntimeError, match="the package's sources are not under"):
        run_keys.code_digest((tmp_path / "empty", tmp_path / "site-packages" / "nothing"))
    assert run_keys.robot_folder() == PACKAGE_ROOT / "urdf"  # a checkout: its robot model too


def test_the_code_digest_refuses_folders_without_the_running_code(tmp_path, monkeypatch):
    """A layout where ``__path__`` holds only a stub (catkin's devel ``__init__.py``) keys nothing."""
    stub = tmp_path / "devel" / "pr2_assembly"
    stub.mkdir(parents=True)
    (stub / "__init__.py").write_text("# a generated stub\n")
    monkeypatch.setattr(run_keys, "package_folders", lambda: [stub])
    with pytest.raises(RuntimeError, match="the package's sources are not under"):
        run_keys.code_digest()


def sleeping_run(job):
    """A run that would take minutes: the pool must end it."""
    time.sleep(300)
    return job


class _RecordedPool(ProcessPoolExecutor):
    """The sweep's pool, recording its worker processes; ``stop_at_submit``: Ctrl-C there."""

    made: ClassVar[list] = []
    stop_at_submit = 0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.workers, self.submitted = [], 0
        _RecordedPool.made.append(self)

    def submit(self, *args, **kwargs):
        future = super().submit(*args, **kwargs)
        self.workers += [p for p in (self._processes or {}).values() if p not in self.workers]
        self.submitted += 1
        if self.submitted == self.stop_at_submit:
            raise KeyboardInterrupt
        return future


def _ended(process) -> bool:
    """The worker has exited. Not ``is_alive()`` alone: the pool's manager thread may reap the
    child first, and then this thread's ``waitpid`` fails and ``is_alive()`` reads True for a
    while although the process is gone."""
    process.join(2.0)
    if process.exitcode is not None:
        return True
    try:
        with open(f"/proc/{process.pid}/stat") as stat:
            return stat.read().split(") ", 1)[1].startswith(("Z", "X"))
    except FileNotFoundError:
        return True  # reaped


def _bar_stopped(*_args, **_kwargs):
    raise KeyboardInterrupt  # Ctrl-C once the runs are submitted, before the first is taken


@pytest.mark.parametrize("where", ["submit", "progress bar"])
def test_a_stop_while_the_pool_starts_ends_its_workers(where, monkeypatch, capsys):
    monkeypatch.setattr(sweep, "ProcessPoolExecutor", _RecordedPool)
    monkeypatch.setattr(_RecordedPool, "made", [])
    monkeypatch.setattr(_RecordedPool, "stop_at_submit", 2 if where == "submit" else 0)
    if where == "progress bar":
        monkeypatch.setattr(sweep, "tqdm", _bar_stopped)
    try:
        with pytest.raises(stopping.Stopped, match="stopped: fake: 0 of 4 runs finished, not saved"):
            sweep.run_sweep(sleeping_run, ["a", "b", "c", "d"], workers=2, desc="fake")
        (pool,) = _RecordedPool.made
        assert pool.workers and all(_ended(p) for p in pool.workers)  # ended, not waited for
        assert "stopped" not in capsys.readouterr().err  # the command prints the line, not the library
    finally:
        for process in (p for pool in _RecordedPool.made for p in pool.workers if p.is_alive()):
            process.kill()  # this test's own workers, should the assertion fail


def test_the_bench_command_says_what_an_interrupt_outside_the_sweep_keeps(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench_cli, "DATA", tmp_path)
    log = tmp_path / "task.partial.jsonl"
    words = ["a", "b", "c"]

    def stopped_after_its_sweep(args):  # e.g. Ctrl-C while it writes its database
        _sweeping_bench(str.upper, words)(args)
        raise KeyboardInterrupt

    monkeypatch.setitem(bench_cli.BENCHES, "task", stopped_after_its_sweep)
    assert bench_cli.main(["task", "--no-write", "--workers", "1"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "bench: interrupted while running bench task (outside its sweeps: its data, database or "
        f"plots); {log} is kept with its 3 runs: the same command with --resume reuses them"
    )
    monkeypatch.setitem(bench_cli.BENCHES, "task", _sweeping_bench(_never_run, words))
    assert bench_cli.main(["task", "--no-write", "--workers", "1", "--resume"]) == 0  # no run again
    assert "fake: runs=3" in capsys.readouterr().out and not log.exists()

    def interrupted_digest():
        raise KeyboardInterrupt

    monkeypatch.setattr(partial_module, "code_digest", interrupted_digest)
    assert bench_cli.main(["task", "--no-write"]) == 130
    assert capsys.readouterr().err.strip() == (
        "bench: interrupted while hashing the code and opening the partial log; no partial log "
        "was opened (a saved one is untouched)"
    )


def _never_run(job):
    raise AssertionError(f"{job}: a saved run ran again")


def terminated_run(job):
    """SIGTERM to this process during the second run (as ``kill PID`` does)."""
    if job == "b":
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    return job.upper()


def test_the_bench_command_stopped_by_sigterm_exits_143(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench_cli, "DATA", tmp_path)
    monkeypatch.setitem(bench_cli.BENCHES, "task", _sweeping_bench(terminated_run, ["a", "b", "c"]))
    assert bench_cli.main(["task", "--no-write", "--workers", "1"]) == 128 + signal.SIGTERM
    assert (
        f"bench: stopped: fake: 1 of 3 runs saved in {tmp_path / 'task.partial.jsonl'}"
        in capsys.readouterr().err
    )
    assert not stopping.STOP.requested
    stopping.stop_point("later")  # the stop was the sweep's: the rest of the process runs on


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
@pytest.mark.parametrize("parent_alive", [True, False])
def test_a_worker_whose_sweep_died_before_prctl_exits_at_once(parent_alive):
    parent = os.getpid() if parent_alive else os.getpid() + 4_000_000  # no such parent: it died
    child = os.fork()
    if child == 0:  # the worker: never returns into pytest
        try:
            sweep._die_with_parent(parent)
            os._exit(0)
        finally:
            os._exit(99)
    _, status = os.waitpid(child, 0)
    assert os.waitstatus_to_exitcode(status) == (0 if parent_alive else sweep.PARENT_GONE)
