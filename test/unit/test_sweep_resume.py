"""A stopped sweep keeps its finished runs, and ``--resume`` runs only the others (issue 28).

Runs are faked (no pipeline): each returns a result built from its job, with a NaN and, on odd
seeds, a tuple (stored pickled), and appends its job to a calls file, so a test sees which jobs
ran in whichever process. A sweep is stopped by a run raising KeyboardInterrupt, or by SIGKILL or
SIGTERM sent to a sweep running two forked workers in a child process.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ompl_runs import COLUMNS, experiment_runs

from pr2_assembly.authoring import FURNITURE_BENCH_MODELS as MODELS
from pr2_assembly.bench import bench_furniture_bench, stopping, sweep
from pr2_assembly.bench.partial import OtherSweepError, PartialLog, read_records
from pr2_assembly.bench.run_keys import folder_digest, job_key
from pr2_assembly.cli import bench as bench_cli
from pr2_assembly.model import PACKAGE_ROOT

JOBS = [("w_a", seed) for seed in range(3)] + [("w_b", seed) for seed in range(3)]
ARGS = {"which": "fake", "seeds": 3}
STOP = {"at": None, "calls": None}  # set by the tests; forked workers inherit them


def fake_run(job):
    """A made-up run; ``STOP["at"]``: the job that does not finish (raises KeyboardInterrupt,
    or with ``"block"`` in the calls path waits until the sweep is killed)."""
    world, seed = job
    if list(job) == STOP["at"]:
        if "block" in str(STOP["calls"]):
            while True:  # a long run: the sweep is killed during it
                time.sleep(0.05)
        raise KeyboardInterrupt
    with open(STOP["calls"], "a") as calls:
        calls.write(json.dumps([world, seed, os.getpid()]) + "\n")
    result = {"world": world, "seed": seed, "err": seed / 7, "missing": math.nan}
    return result | ({"pair": (seed, world)} if seed % 2 else {})


def _calls(path: Path) -> list[list]:
    return [json.loads(line)[:2] for line in path.read_text().splitlines()] if path.exists() else []


def _same(a, b) -> bool:
    """Equal by meaning: the same types and values, NaN equal to NaN (``repr`` shows both)."""
    return repr(a) == repr(b)


@pytest.fixture
def calls(tmp_path, monkeypatch):
    monkeypatch.setitem(STOP, "calls", tmp_path / "calls.txt")
    monkeypatch.setitem(STOP, "at", None)
    return tmp_path / "calls.txt"


def _stopped_after(k: int, log: Path, calls: Path, capsys, workers: int = 1) -> PartialLog:
    """A sweep of JOBS whose run k raises KeyboardInterrupt: the log it leaves."""
    STOP["at"] = list(JOBS[k])
    with PartialLog.open(log, ARGS, resume=False)[0] as partial, pytest.raises(KeyboardInterrupt) as stop:
        sweep.run_sweep(fake_run, JOBS, workers=workers, partial=partial, desc="fake")
    STOP["at"] = None
    assert f"fake: {k} of {len(JOBS)} runs saved in {log}" in str(stop.value)
    return partial


def test_a_sweep_stopped_after_k_runs_keeps_them_and_resume_runs_the_rest(tmp_path, calls, capsys):
    whole = sweep.run_sweep(fake_run, JOBS, workers=1)
    calls.unlink()
    log = tmp_path / "fake.partial.jsonl"
    _stopped_after(4, log, calls, capsys)
    records, _ = read_records(log)
    assert [r["stage"] for r in records[1:]] == ["fake"] * 4  # the header, then a line a run
    assert sum("pickle" in r for r in records[1:]) == 1  # w_a seed 1's tuple would come back a list
    calls.unlink()
    partial, note = PartialLog.open(log, ARGS, resume=True)
    assert note == f"resume: 4 saved runs in {log}"
    with partial:
        resumed = sweep.run_sweep(fake_run, JOBS, workers=1, partial=partial, desc="fake")
    assert _calls(calls) == [list(j) for j in JOBS[4:]]  # only the runs not saved
    assert _same(resumed, whole)
    assert len(read_records(log)[0]) == 1 + len(JOBS)


def test_a_torn_last_line_is_ignored_and_cut_before_the_next_run(tmp_path, calls, capsys):
    log = tmp_path / "fake.partial.jsonl"
    _stopped_after(2, log, calls, capsys)
    whole_lines = log.read_bytes()
    with open(log, "ab") as torn:  # a kill in the middle of a record
        torn.write(b'{"sweep": "x", "stage": "fake", "job": "[\\"w_a\\", 2]#0", "res')
    partial, _ = PartialLog.open(log, ARGS, resume=True)
    assert len(partial.saved) == 2 and log.read_bytes() == whole_lines
    calls.unlink()
    with partial:
        resumed = sweep.run_sweep(fake_run, JOBS, workers=1, partial=partial, desc="fake")
    assert _calls(calls) == [list(j) for j in JOBS[2:]]
    assert [r["seed"] for r in resumed] == [0, 1, 2, 0, 1, 2]
    lines = log.read_bytes().splitlines()
    assert len(lines) == 1 + len(JOBS) and all(json.loads(line) for line in lines)


def test_runs_of_other_arguments_or_code_are_not_reused(tmp_path, calls, capsys):
    log = tmp_path / "fake.partial.jsonl"
    _stopped_after(3, log, calls, capsys)
    saved = log.read_bytes()
    other = r"holds 3 runs of another sweep \(seeds=3 there, 4 here\); --fresh drops them"
    with pytest.raises(OtherSweepError, match=other):
        PartialLog.open(log, {**ARGS, "seeds": 4}, resume=True)
    with pytest.raises(OtherSweepError, match=other):  # without --resume too: runs are kept
        PartialLog.open(log, {**ARGS, "seeds": 4}, resume=False)
    with pytest.raises(OtherSweepError, match="the code differs"):
        PartialLog.open(log, ARGS, resume=True, code="0123456789abcdef")
    assert log.read_bytes() == saved  # refused: the other sweep's runs stay for its own rerun
    with PartialLog.open(log, {**ARGS, "seeds": 4}, resume=False, fresh=True)[0] as partial:
        assert partial.saved == {} and len(read_records(log)[0]) == 1
    assert PartialLog.open(log, ARGS, resume=False, fresh=True)[1] == ""  # nothing dropped


def test_a_sweep_of_other_jobs_reuses_only_the_runs_it_shares(tmp_path, calls, capsys):
    """Keys are the jobs: a run is reused only by a job equal to the one that made it."""
    log = tmp_path / "fake.partial.jsonl"
    _stopped_after(2, log, calls, capsys)
    partial, _ = PartialLog.open(log, ARGS, resume=True)
    calls.unlink()
    with partial:
        sweep.run_sweep(fake_run, [("w_a", 1), ("w_c", 0)], workers=1, partial=partial, desc="fake")
    assert _calls(calls) == [["w_c", 0]]
    assert _same(partial.reused("fake", ['["w_a", 0]#0']), {0: fake_run(("w_a", 0))})  # the key is right
    assert partial.reused("other stage", ['["w_a", 0]#0']) == {}  # another sweep of the bench


def test_a_task_folder_keys_by_its_content_not_its_path(tmp_path):
    world = PACKAGE_ROOT / "worlds" / "three_blocks"
    (tmp_path / "three_blocks").symlink_to(world)
    assert job_key((str(world), 0)) == job_key((str(tmp_path / "three_blocks"), 0))
    assert job_key((sweep.bundle(world), 0)) == job_key((world, 0))  # shipped to a cluster
    assert folder_digest(world) == sweep.bundle(world).digest
    assert job_key((str(world), 0)) != job_key((str(PACKAGE_ROOT / "worlds" / "table"), 0))


def _made(model: str, _scale: float, out: Path, _scene: Path) -> str:
    """make_task faked: a task folder of the same bytes each time, for the stool and the desk;
    each call is recorded (``["make", model]``), and ``STOP["at"] == ["make", model]`` stops it."""
    if ["make", model] == STOP["at"]:
        raise KeyboardInterrupt
    with open(STOP["calls"], "a") as calls:
        calls.write(json.dumps(["make", model, os.getpid()]) + "\n")
    if model not in ("stool", "desk"):
        return "no"
    Path(out).mkdir(parents=True)
    (Path(out) / "task.yaml").write_text(f"name: {model}\n")
    return ""


def fake_pipeline(job):
    """A pipeline run faked; ``STOP["at"]``: the seed of the desk that raises KeyboardInterrupt."""
    folder, seed, method, planner = job
    model = Path(folder).name
    if [model, seed] == STOP["at"]:
        raise KeyboardInterrupt
    with open(STOP["calls"], "a") as calls:
        calls.write(json.dumps([model, seed, os.getpid()]) + "\n")
    run = {"world": f"fb_{model}", "seed": seed, "method": method, "planner": planner}
    ok = not (model == "desk" and seed == 1)
    return run | {"success": ok, "message": "" if ok else "arm: no IK", "max_err_m": 0.002 + seed / 1000}


def _furniture_sweep(folder: Path, partial=None, workers=1) -> tuple[list, list]:
    options = sweep.Options(workers=workers, out_dir=folder / "out", data_dir=folder, partial=partial)
    rows, _line = bench_furniture_bench.run(range(3), options=options)
    return rows, experiment_runs(folder / "furniture_bench.db", (*COLUMNS, "message"))


def _fake_furniture_bench(monkeypatch):
    monkeypatch.setattr(bench_furniture_bench, "_make", _made)
    monkeypatch.setattr(bench_furniture_bench, "run_one", fake_pipeline)
    monkeypatch.setattr(bench_furniture_bench, "plot", lambda rows, scale, path: None)


def _ran(calls: Path) -> list[list]:
    return sorted(c[:2] for c in map(json.loads, calls.read_text().splitlines())) if calls.exists() else []


def test_a_resumed_furniture_bench_gives_the_rows_and_database_of_a_whole_one(tmp_path, calls, monkeypatch):
    """The tasks made are saved with the runs: a resumed sweep makes none of them again (minutes
    a model) and runs only the runs not saved, with a whole sweep's rows and database."""
    _fake_furniture_bench(monkeypatch)
    (tmp_path / "whole").mkdir(), (tmp_path / "stopped").mkdir()
    whole = _furniture_sweep(tmp_path / "whole")
    assert [c for c in _ran(calls) if c[0] == "make"] == [["make", m] for m in sorted(MODELS)]
    log = tmp_path / "stopped" / "fb.partial.jsonl"
    STOP["at"] = ["desk", 2]  # the desk's runs first (sorted models), the stool's after
    with PartialLog.open(log, ARGS, resume=False)[0] as stopped, pytest.raises(KeyboardInterrupt):
        _furniture_sweep(tmp_path / "stopped", stopped)
    STOP["at"] = None
    calls.unlink()
    with PartialLog.open(log, ARGS, resume=True)[0] as resumed:
        assert _same(_furniture_sweep(tmp_path / "stopped", resumed, workers=2), whole)
        assert resumed.reused_runs == len(MODELS) + 2  # every make_task, the desk's first runs
    assert _ran(calls) == [["desk", 2], ["stool", 0], ["stool", 1], ["stool", 2]]  # no make_task
    desk = next(r for r in whole[0] if r["model"] == "desk")
    assert len(whole[1]) == 6 and (desk["assembled"], desk["runs"]) == (2, 3)


def test_a_furniture_bench_stopped_in_make_task_makes_only_the_tasks_left(tmp_path, calls, monkeypatch):
    _fake_furniture_bench(monkeypatch)
    (tmp_path / "whole").mkdir(), (tmp_path / "stopped").mkdir()
    whole = _furniture_sweep(tmp_path / "whole")
    log = tmp_path / "stopped" / "fb.partial.jsonl"
    STOP["at"] = ["make", "stool"]  # the last model: the others' make_task is saved
    with PartialLog.open(log, ARGS, resume=False)[0] as stopped, pytest.raises(KeyboardInterrupt):
        _furniture_sweep(tmp_path / "stopped", stopped)
    STOP["at"] = None
    calls.unlink()
    with PartialLog.open(log, ARGS, resume=True)[0] as resumed:
        assert _same(_furniture_sweep(tmp_path / "stopped", resumed), whole)
    assert _ran(calls) == [["desk", s] for s in range(3)] + [["make", "stool"]] + [
        ["stool", s] for s in range(3)
    ]


def test_the_bench_command_resumes_refuses_other_arguments_and_cleans_up(
    tmp_path, calls, monkeypatch, capsys
):
    def fake_bench(args):
        results = sweep.run_sweep(
            fake_run, JOBS[: args.seeds], **bench_cli._options(args).engine(), desc="fake"
        )
        return [{"runs": len(results)}], f"fake: runs={len(results)}"

    monkeypatch.setattr(bench_cli, "DATA", tmp_path)
    monkeypatch.setitem(bench_cli.BENCHES, "object", fake_bench)
    log = tmp_path / "object-seeds5.partial.jsonl"
    STOP["at"] = list(JOBS[2])
    # one worker: on two, a third run may finish before the sweep sees the stopped one
    assert bench_cli.main(["object", "--seeds", "5", "--no-write", "--workers", "1"]) == 130
    assert "fake: 2 of 5 runs saved in" in capsys.readouterr().err and len(read_records(log)[0]) == 3
    STOP["at"] = None
    assert bench_cli.main(["object", "--seeds", "5", "--no-write"]) == 2  # neither --resume nor --fresh
    assert "holds 2 saved runs of this sweep: the same command with --resume" in capsys.readouterr().err
    calls.unlink()
    # --scale: an argument object does not read, so the same sweep (issue 28 review, SHOULD 5)
    resumed = ["object", "--seeds", "5", "--scale", "4", "--no-write", "--resume", "--workers", "2"]
    assert bench_cli.main(resumed) == 0
    assert sorted(_calls(calls)) == sorted(list(j) for j in JOBS[2:5])  # two workers: any order
    assert "fake: runs=5" in capsys.readouterr().out
    assert not log.exists()  # a finished bench has its runs in its own data


CHILD = """
import sys
sys.path.insert(0, {here!r})
import test_sweep_resume as t
from pr2_assembly.bench import stopping, sweep
from pr2_assembly.bench.partial import PartialLog
t.STOP.update(at={at!r}, calls={calls!r})
partial, _ = PartialLog.open({log!r}, t.ARGS, resume=False)
try:
    sweep.run_sweep(t.fake_run, t.JOBS, workers=2, partial=partial, desc="fake")
except stopping.Stopped as stop:  # as the bench command does
    sys.exit(print(stop, file=sys.stderr) or 128 + stop.signum)
"""
BLOCKS = 4  # the run that never ends; the other five finish


def _killed_child(tmp_path: Path, signum: int) -> tuple[Path, Path, str, int]:
    """A two-worker sweep in a child process, sent ``signum`` once every run but the blocking
    one is saved; its partial log, calls file, stderr and exit status."""
    log, calls = tmp_path / "fake.partial.jsonl", tmp_path / "block_calls.txt"
    here, blocks = str(Path(__file__).parent), list(JOBS[BLOCKS])
    code = CHILD.format(here=here, at=blocks, calls=str(calls), log=str(log))
    with open(tmp_path / "stderr.txt", "w") as err:  # a file: an orphan worker holds no pipe open
        child = subprocess.Popen([sys.executable, "-c", code], stderr=err)
    deadline = time.monotonic() + 300  # waits for the child; nothing is asserted on time
    while len(read_records(log)[0]) < len(JOBS) and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.1)
    assert child.poll() is None, (tmp_path / "stderr.txt").read_text()
    child.send_signal(signum)
    child.wait(timeout=120)
    return log, calls, (tmp_path / "stderr.txt").read_text(), child.returncode


def _job_index(record: dict) -> int:
    return JOBS.index(tuple(json.loads(record["job"].rsplit("#", 1)[0])))


def _gone(pids: set[int]) -> bool:
    """The processes ``pids`` end (or are zombies, dead) within a minute."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if all(_state(p) in ("Z", "") for p in pids):
            return True
        time.sleep(0.1)
    return False


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1][:1]
    except OSError:
        return ""


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_two_worker_sweep_keeps_its_runs_and_resumes_on_two_workers(tmp_path, signum, calls):
    log, block_calls, err, status = _killed_child(tmp_path, signum)
    records, _ = read_records(log)
    saved = sorted(map(_job_index, records[1:]))
    assert saved == [k for k in range(len(JOBS)) if k != BLOCKS]
    workers = {json.loads(line)[2] for line in block_calls.read_text().splitlines()}
    try:
        assert _gone(workers)  # no orphan worker runs on, even when the sweep had no time to end them
    finally:
        for pid in workers:  # this test's own processes, should the assertion fail
            if _state(pid) not in ("Z", ""):
                os.kill(pid, signal.SIGKILL)
    if signum == signal.SIGTERM:
        assert (
            f"fake: 5 of 6 runs saved in {log}; the same command with --resume runs only the other 1" in err
        )
    if signum == signal.SIGTERM:
        assert status == 128 + signal.SIGTERM  # as a shell reports a process SIGTERM ended
    with PartialLog.open(log, ARGS, resume=True)[0] as partial:
        resumed = sweep.run_sweep(fake_run, JOBS, workers=2, partial=partial, desc="fake")
    assert _calls(calls) == [list(JOBS[BLOCKS])]
    calls.unlink()
    assert _same(resumed, sweep.run_sweep(fake_run, JOBS, workers=1))


def _stop_at(k: int):
    """A progress-bar ``describe`` that stops the sweep (Ctrl-C) once ``k`` runs are saved:
    it is called after each run is saved, in the sweep's own process."""
    seen = []

    def describe(job) -> str:
        seen.append(job)
        if len(seen) == k:
            raise KeyboardInterrupt
        return str(job)

    return describe


WORDS = [f"word{k}" for k in range(6)]


def _stop_and_resume(tmp_path, capsys, **engine) -> None:
    """Stopped after 2 runs, resumed on the same engine: only 4 runs appended, every result."""
    log = tmp_path / "words.partial.jsonl"
    with PartialLog.open(log, ARGS, resume=False)[0] as partial, pytest.raises(KeyboardInterrupt) as stop:
        sweep.run_sweep(str.upper, WORDS, **engine, partial=partial, desc="words", describe=_stop_at(2))
    assert "words: 2 of 6 runs saved" in str(stop.value)
    assert len(read_records(log)[0]) == 1 + 2
    with PartialLog.open(log, ARGS, resume=True)[0] as partial:
        assert sweep.run_sweep(str.upper, WORDS, **engine, partial=partial, desc="words") == [
            w.upper() for w in WORDS
        ]
    records, _ = read_records(log)
    assert partial.reused_runs == 2 and len(records) == 1 + 6  # the 4 others ran, once each
    assert sorted(r["result"] for r in records[1:]) == sorted(w.upper() for w in WORDS)


def test_two_local_workers_stopped_in_the_sweep_s_process_resume(tmp_path, capsys):
    _stop_and_resume(tmp_path, capsys, workers=2)


def test_a_dask_sweep_stopped_and_resumed_on_a_local_cluster(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, processes=True
    ) as cluster:
        _stop_and_resume(tmp_path, capsys, scheduler=cluster.scheduler_address)


def swallowing_run(job):
    """A run that gets SIGTERM and swallows the KeyboardInterrupt (as code called from C, a gc
    callback, does: Python prints and drops it), then returns as if nothing happened."""
    if job == "word2":
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # the handler runs between two bytecodes
                time.sleep(0.001)
        except KeyboardInterrupt:
            pass
    return job.upper()


def test_a_stop_the_run_swallowed_still_stops_the_sweep_and_the_run_is_not_saved(tmp_path, capsys):
    log = tmp_path / "words.partial.jsonl"
    sigint_before = signal.getsignal(signal.SIGINT)  # ignored when the suite runs under nohup
    with PartialLog.open(log, ARGS, resume=False)[0] as partial, pytest.raises(KeyboardInterrupt) as stop:
        sweep.run_sweep(swallowing_run, WORDS, workers=1, partial=partial, desc="words")
    assert "words: 2 of 6 runs saved" in str(stop.value) and stop.value.signum == signal.SIGTERM
    assert not stopping.STOP.requested  # the stop was the sweep's: later code runs on
    stopping.stop_point("a later run's step")
    assert [r["result"] for r in read_records(log)[0][1:]] == ["WORD0", "WORD1"]  # not word2's
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the sweep's handler is gone
    assert signal.getsignal(signal.SIGINT) is sigint_before
    with PartialLog.open(log, ARGS, resume=True)[0] as partial:
        assert sweep.run_sweep(str.upper, WORDS, workers=1, partial=partial, desc="words") == [
            w.upper() for w in WORDS
        ]
