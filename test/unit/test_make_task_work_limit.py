"""make_task's ``--time-limit`` counts work, not wall time: the same model on the same seed is
written or refused the same way however slow the machine is; wall time only caps it from
outside (``max(60 s, 10 x limit)``), and a stage that counts no work ends there.

Slowness is simulated with a sleep in every counted call (planner and geometry units), as
test_work_clock.py does for the searches; nothing here asserts on how long anything took.
"""

from __future__ import annotations

import re
import time

import pytest
import trimesh
from world_meaning import assert_same_world

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring.progress import Progress, TimeLimitError, capped, finished, running
from pr2_assembly.cli.make_task import main as make_task_cli
from pr2_assembly.model import work_clock

SLOW_S = 1e-3  # added to every counted call of the slowed runs (about 1.5 times the wall time)


def _side_table(folder):
    """A top with four legs touching it from below, one STL a part, in the assembled frame."""
    folder.mkdir()
    trimesh.creation.box((0.24, 0.24, 0.015)).apply_translation((0, 0, 0.1275)).export(folder / "top.stl")
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg = trimesh.creation.box((0.025, 0.025, 0.12)).apply_translation((sx * 0.09, sy * 0.09, 0.06))
        leg.export(folder / f"leg_{k + 1}.stl")
    return folder


def _slowed(monkeypatch):
    """Every counted call of the clock (planner and geometry units) sleeps first."""
    tick, tick_geometry = work_clock.tick, work_clock.tick_geometry

    def slow_tick(units: int = 1) -> None:
        time.sleep(SLOW_S)
        tick(units)

    def slow_geometry(units: int) -> None:
        time.sleep(SLOW_S)
        tick_geometry(units)

    monkeypatch.setattr(work_clock, "tick", slow_tick)
    monkeypatch.setattr(work_clock, "tick_geometry", slow_geometry)


def _counted(source, out, limit_s):
    """``(error message or None, work units counted)`` of one make_task."""
    began = work_clock.all_units()
    try:
        make_task(source, out, seed=3, time_limit_s=limit_s)
    except TimeLimitError as error:
        return str(error), work_clock.all_units() - began
    return None, work_clock.all_units() - began


@pytest.fixture(scope="module")
def counted(tmp_path_factory):
    """The side table's source, and the work units its make_task counts (caches warm: a first
    run fills the process's geometry caches, which a later run finds full)."""
    root = tmp_path_factory.mktemp("work_limit")
    source = _side_table(root / "assembled")
    _counted(source, root / "warm", None)
    error, units = _counted(source, root / "idle", None)
    assert error is None
    return source, root / "idle", units


def test_the_side_table_counts_work_within_the_default_limit(counted):
    _, _, units = counted
    assert 0 < units < work_clock.units_for(120.0)


def test_a_slowed_make_task_counts_the_same_work_and_writes_the_same_task(counted, tmp_path, monkeypatch):
    source, idle, units = counted
    _slowed(monkeypatch)
    error, slowed_units = _counted(source, tmp_path / "slowed", 120.0)
    assert error is None
    assert slowed_units == units
    assert_same_world(tmp_path / "slowed", idle)


def test_a_slowed_make_task_is_refused_at_the_same_stage_and_count(counted, tmp_path, monkeypatch):
    source, _, units = counted
    limit_s = round(0.5 * units / work_clock.UNITS_PER_S, 3)  # half the work it needs
    error, refused_units = _counted(source, tmp_path / "idle", limit_s)
    _slowed(monkeypatch)
    slowed_error, slowed_refused_units = _counted(source, tmp_path / "slowed", limit_s)
    assert error is not None and "\n" not in error
    assert error.startswith(f"time limit of {limit_s:g} s reached while ")
    assert _without_wall(slowed_error) == _without_wall(error)  # stage and work seconds
    assert slowed_refused_units == refused_units < units
    assert not (tmp_path / "idle").exists() and not (tmp_path / "slowed").exists()  # nothing written


def _without_wall(message: str) -> str:
    """A limit's message without its wall seconds (the one part that differs under load)."""
    assert re.search(r", \d+ s wall\)$", message), message
    return re.sub(r", \d+ s wall\)$", "", message)


def test_the_limit_error_is_one_cli_line_naming_the_stage(counted, tmp_path, capsys):
    source, _, _ = counted
    out = tmp_path / "cli"
    assert make_task_cli(["--assembled", str(source), "--out", str(out), "--time-limit", "0.001"]) == 1
    (line,) = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]
    assert line.startswith("error: make_task: time limit of 0.001 s reached while ")
    assert "(--time-limit, work seconds; " in line and not out.exists()


def _tiny_cap(monkeypatch):
    """Every wall cap 0.2 s (the minimum and factor of :func:`work_clock.cap_for`)."""
    monkeypatch.setattr(work_clock, "WALL_CAP_MIN_S", 0.2)
    monkeypatch.setattr(work_clock, "WALL_CAP_FACTOR", 0.0)


def test_the_wall_cap_ends_a_stage_that_counts_no_work(monkeypatch):
    _tiny_cap(monkeypatch)
    progress = Progress(1.0)
    progress.stage("decomposing the parts")
    with pytest.raises(work_clock.WallCapError) as raised:
        for _ in range(1000):  # a convex decomposition's wait: its work is in a child process
            time.sleep(0.01)
            progress.beat("waiting")
    message = str(raised.value)
    assert message.startswith(
        "wall-clock safety cap: make_task ran past 0.2 s of wall time while decomposing"
    )
    assert "(--time-limit 1 work s, 0 counted)" in message and "\n" not in message


def test_a_planning_call_that_counts_no_work_ends_at_the_cap_naming_the_stage(monkeypatch):
    _tiny_cap(monkeypatch)
    progress = Progress(1.0)
    progress.stage_name = "task planning the goal assembly"
    token = running(progress)
    try:
        stage = "while task planning the goal assembly"
        with pytest.raises(work_clock.WallCapError, match=stage), capped():
            for _ in range(1000):
                time.sleep(0.01)
                work_clock.check_wall()  # the call's own decision points
    finally:
        finished(token)


def test_counted_work_ends_make_task_at_its_limit_however_little_wall_time_passed():
    progress = Progress(0.01)  # 270 units
    progress.stage("placing the assembly")
    work_clock.tick_geometry(269)
    progress.check()  # one unit short
    work_clock.tick(1)
    with pytest.raises(TimeLimitError, match=r"^time limit of 0.01 s reached while placing the assembly \("):
        progress.check()
