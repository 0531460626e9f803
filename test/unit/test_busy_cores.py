"""A wall-clock budget spent on busy cores says so in its message (model/busy_cores.py)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from pr2_assembly.model import busy_cores, load_task, work_clock
from pr2_assembly.model.busy_cores import BUSY_SHARE, Stopwatch, busy_note
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.task_planning import plan as plan_task

WORLDS = Path(__file__).resolve().parents[2] / "worlds"


def test_a_process_that_had_the_cpu_gets_no_note():
    assert busy_note(8.0, 7.9) == "" and busy_note(8.0, BUSY_SHARE * 8.0) == ""
    assert busy_note(0.0, 0.0) == ""


def test_a_process_that_waited_for_the_cpu_is_told_how_much_it_had():
    note = busy_note(8.04, 1.93)
    assert note == " (busy cores: this process had 1.9 s of CPU in those 8.0 s)"


def test_the_stopwatch_measures_wall_and_cpu_time_since_its_start(monkeypatch):
    clocks = {"wall": 100.0, "cpu": 10.0}
    monkeypatch.setattr(busy_cores.time, "perf_counter", lambda: clocks["wall"])
    monkeypatch.setattr(busy_cores.time, "process_time", lambda: clocks["cpu"])
    clock = Stopwatch.start()
    clocks.update(wall=110.0, cpu=12.0)  # 2 s of CPU in 10 s of wall time
    assert clock.busy_note() == " (busy cores: this process had 2.0 s of CPU in those 10.0 s)"
    clocks.update(cpu=19.0)
    assert clock.busy_note() == ""


def test_a_task_planning_wall_cap_on_busy_cores_says_so(monkeypatch):
    """The work budget's timeout has no note (work does not slow down); the wall cap's has."""
    task = load_task(WORLDS / "table")
    plan = plan_task(task, method="verified", time_budget_s=1e-6)
    assert plan.error_code == ErrorCode.TIMEOUT and not plan.success
    assert plan.message == "time budget of 0.0 s exceeded"
    monkeypatch.setattr(busy_cores.time, "process_time", lambda: 0.0)  # as if it never ran
    monkeypatch.setattr(work_clock, "cap_for", lambda budget_s: 0.0)
    with pytest.raises(work_clock.WallCapError) as capped:
        plan_task(task, method="verified", time_budget_s=10.0)
    assert capped.value.code == ErrorCode.TIMEOUT
    note = "task planning ran past 0.0 s of wall time (busy cores: this process had 0.0 s of CPU"
    assert note in str(capped.value)


def test_the_stopwatchs_elapsed_cpu_counts_its_children(monkeypatch):
    """CoACD runs in a forked child: ``time.process_time`` alone left its seconds out."""
    clocks = {"wall": 100.0, "cpu": 10.0, "user": 1.0, "sys": 0.5}
    monkeypatch.setattr(busy_cores.time, "perf_counter", lambda: clocks["wall"])
    monkeypatch.setattr(busy_cores.time, "process_time", lambda: clocks["cpu"])
    usage = lambda who: SimpleNamespace(ru_utime=clocks["user"], ru_stime=clocks["sys"])  # noqa: E731
    monkeypatch.setattr(busy_cores.resource, "getrusage", usage)
    clock = Stopwatch.start()
    clocks.update(wall=110.0, cpu=12.0, user=5.0, sys=1.5)  # 2 s here, 4 + 1 s in a child
    assert clock.elapsed() == pytest.approx((10.0, 7.0))
    assert clock.busy_note() == " (busy cores: this process had 2.0 s of CPU in those 10.0 s)"


def test_the_pipelines_stage_times_count_a_childs_cpu():
    import multiprocessing

    from pr2_assembly.pipeline import stages
    from pr2_assembly.pipeline.report import AssemblyReport

    report = AssemblyReport(task="t", seed=0)
    spin = multiprocessing.get_context("fork").Process(target=_spin, args=(0.3,))
    stages._timed(report, "task", lambda: (spin.start(), spin.join()))
    assert report.cpu_s["task"] >= 0.2 and report.timings_s["task"] >= 0.3


def _spin(seconds: float) -> None:
    import time

    end = time.process_time() + seconds
    while time.process_time() < end:
        pass
