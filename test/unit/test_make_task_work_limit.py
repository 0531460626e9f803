"""make_task's ``--time-limit`` counts work, not wall time: the same model on the same seed is
written or refused the same way however slow the machine is and whatever the process ran before
(make_task starts with its caches empty: ``work_clock.fresh_memos``); wall time only caps it from
outside (``max(60 s, 30 x limit)``), and a stage that counts no work ends there.

Slowness is simulated with a sleep in every counted call (planner and geometry units), as
test_work_clock.py does for the searches; nothing here asserts on how long anything took.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
from world_meaning import assert_same_world

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring import progress as progress_module
from pr2_assembly.authoring.progress import Progress, TimeLimitError, capped, finished, running
from pr2_assembly.cli.make_task import main as make_task_cli
from pr2_assembly.model import solids, work_clock

SLOW_S = 1e-3  # added to every counted call of the slowed runs (about 1.5 times the wall time)


def _legs(folder):
    """Four legs touching a top at z 0.12 from below, one STL a leg, in the assembled frame."""
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg = trimesh.creation.box((0.025, 0.025, 0.12)).apply_translation((sx * 0.09, sy * 0.09, 0.06))
        leg.export(folder / f"leg_{k + 1}.stl")


def _side_table(folder):
    """A top with four legs touching it from below, one STL a part, in the assembled frame."""
    folder.mkdir()
    trimesh.creation.box((0.24, 0.24, 0.015)).apply_translation((0, 0, 0.1275)).export(folder / "top.stl")
    _legs(folder)
    return folder


def _notched_table(folder):
    """The side table's legs under a top with a notch in one edge: not convex, so CoACD
    decomposes it (in a child process, its waiting hook called), and its grasps are proposed
    on more than a box's faces."""
    folder.mkdir()
    outline = np.array(
        [
            (-0.12, -0.12),
            (0.12, -0.12),
            (0.12, 0.12),
            (0.04, 0.12),
            (0.04, 0.04),
            (-0.04, 0.04),
            (-0.04, 0.12),
            (-0.12, 0.12),
        ]
    )
    triangles = np.array([(0, 1, 4), (0, 4, 5), (1, 2, 3), (1, 3, 4), (0, 5, 6), (0, 6, 7)])
    top = trimesh.creation.extrude_triangulation(outline, triangles, 0.015)
    top.apply_translation((0, 0, 0.12)).export(folder / "top.stl")
    _legs(folder)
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


def _decomposing(monkeypatch, cache) -> list:
    """Every convex decomposition of the runs that follow done afresh (no cache on disk or in
    the process) with its waiting hook called every 10 ms of wall time: the hook's calls, a
    list of what it waited for, are returned (the hook runs at wall-clock moments, as many
    more on a loaded machine)."""
    from collections import OrderedDict

    from pr2_assembly.model import shapes

    monkeypatch.setenv("PR2_ASSEMBLY_CACHE", str(cache))
    monkeypatch.setattr(solids, "_memory", {})
    monkeypatch.setattr(solids, "_shapes", {})
    monkeypatch.setattr(shapes, "_decomposed", OrderedDict())
    monkeypatch.setattr(solids, "POLL_S", 0.01)
    waited, waiting = [], Progress.waiting

    def counted_waiting(self, what):
        waited.append(what)
        waiting(self, what)

    monkeypatch.setattr(Progress, "waiting", counted_waiting)
    return waited


@pytest.fixture(scope="module")
def counted(tmp_path_factory):
    """The side table's source, the task it writes and the work units it counts."""
    root = tmp_path_factory.mktemp("work_limit")
    source = _side_table(root / "assembled")
    error, units = _counted(source, root / "idle", None)
    assert error is None
    return source, root / "idle", units


@pytest.fixture(scope="module")
def notched(tmp_path_factory):
    """The notched table's source, the task it writes and the work units it counts (its top
    decomposed afresh)."""
    root = tmp_path_factory.mktemp("notched")
    source = _notched_table(root / "assembled")
    with pytest.MonkeyPatch.context() as monkeypatch:
        waited = _decomposing(monkeypatch, root / "cache")
        error, units = _counted(source, root / "idle", None)
    assert error is None and waited  # CoACD ran, and make_task waited for it
    return source, root / "idle", units


def test_the_side_table_counts_its_work_within_the_default_limit(counted):
    """Rays, BVHs, broad-phase queries and contacts of five parts' grasps, placements and
    plans: more than 0.5 work s (fewer units would mean the geometry went uncounted), well
    within 120."""
    _, _, units = counted
    assert work_clock.units_for(0.5) < units < work_clock.units_for(120.0)


def test_a_second_make_task_in_the_process_counts_the_same(counted, tmp_path):
    """The first run filled the process's caches (grasp proposals, BVHs, patches): the second
    empties them first, so it counts what the first did (before, 10,329 units of 30,997)."""
    source, first, units = counted
    error, again = _counted(source, tmp_path / "again", None)
    assert error is None and again == units
    assert_same_world(tmp_path / "again", first)


def test_a_second_make_task_while_one_runs_in_the_process_is_refused_in_one_line(counted, tmp_path):
    """Each make_task empties the counted caches at its start: one started in another thread
    while the first runs would take the first's caches away midway, so it is refused (BUSY),
    and the first writes its task as alone."""
    import threading

    from pr2_assembly.authoring import task_making
    from pr2_assembly.model.errors import AssemblyError, ErrorCode

    source, first, _ = counted
    started, release, refused = threading.Event(), threading.Event(), []
    real = task_making._make_task

    def held(*args):
        started.set()
        release.wait(60)
        return real(*args)

    task_making._make_task = held
    try:
        runner = threading.Thread(target=make_task, args=(source, tmp_path / "first"), kwargs={"seed": 3})
        runner.start()
        assert started.wait(60)
        busy = r"^make_task: another make_task is running in this process"
        with pytest.raises(AssemblyError, match=busy) as err:
            make_task(source, tmp_path / "second", seed=3)
        refused.append(err.value.code)
    finally:
        release.set()
        runner.join(300)
        task_making._make_task = real
    assert refused == [ErrorCode.BUSY] and "\n" not in str(err.value)
    assert not (tmp_path / "second").exists()
    assert_same_world(tmp_path / "first", first)


_FRESH_PROCESS = """
import json, sys
from pr2_assembly.authoring import make_task
from pr2_assembly.model import work_clock
make_task(sys.argv[1], sys.argv[2], seed=3, time_limit_s=None)
print(json.dumps(work_clock.all_units()))
"""


def test_a_model_sharing_meshes_counts_what_it_counts_in_a_fresh_process(counted, tmp_path):
    """The notched table shares the side table's legs: after the side table ran here, it counts
    what it counts in a process that ran nothing before (the arm's warm-up IK not counted)."""
    _side, _, _ = counted
    source = _notched_table(tmp_path / "assembled")
    error, here = _counted(source, tmp_path / "here", None)
    assert error is None
    fresh = subprocess.run(
        [sys.executable, "-c", _FRESH_PROCESS, str(source), str(tmp_path / "fresh")],
        capture_output=True,
        text=True,
        env=dict(os.environ),
        check=True,
    )
    assert json.loads(fresh.stdout.splitlines()[-1]) == here


def test_a_slowed_make_task_counts_the_same_work_and_writes_the_same_task(notched, tmp_path, monkeypatch):
    """Slowed and with its decomposition waited for afresh, the notched table counts the same
    units and writes the same task."""
    source, idle, units = notched
    waited = _decomposing(monkeypatch, tmp_path / "cache")
    _slowed(monkeypatch)
    error, slowed_units = _counted(source, tmp_path / "slowed", 120.0)
    assert error is None and waited
    assert slowed_units == units
    assert_same_world(tmp_path / "slowed", idle)


@pytest.mark.parametrize("share", [0.05, 0.5])
def test_a_slowed_make_task_is_refused_at_the_same_stage_and_count(notched, tmp_path, monkeypatch, share):
    """Refused at 5% (while its top is decomposed early on) and at half of the work it needs:
    the same message and count idle and slowed, the waiting hook called in both."""
    source, _, units = notched
    limit_s = round(share * units / work_clock.UNITS_PER_S, 3)
    _decomposing(monkeypatch, tmp_path / "cache")
    error, refused_units = _counted(source, tmp_path / "idle", limit_s)
    _decomposing(monkeypatch, tmp_path / "cache_slowed")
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
    """make_task's wall cap 0.2 s (the minimum and factor of :func:`.progress.cap_for`)."""
    monkeypatch.setattr(progress_module, "CAP_MIN_S", 0.2)
    monkeypatch.setattr(progress_module, "CAP_FACTOR", 0.0)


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


@pytest.mark.parametrize("limit", ["nan", "-1", "0", "inf"])
def test_the_cli_refuses_a_time_limit_that_is_not_a_positive_number(limit, tmp_path, capsys):
    out = tmp_path / "cli"
    assert make_task_cli(["--assembled", str(tmp_path), "--out", str(out), "--time-limit", limit]) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("error: make_task: --time-limit must be a positive, finite number of work seconds")
    assert not out.exists()


def test_the_decompositions_waiting_hook_checks_the_wall_cap_not_the_limit(monkeypatch):
    """The hook runs at wall-clock moments: past the limit it does not raise (the next tick
    does, at its count), past the cap it does."""
    progress = Progress(0.01)  # 270 units
    progress.stage("measuring contacts")
    work_clock.tick_geometry(270)
    progress.waiting("convex decomposition of a 12-triangle piece")
    with pytest.raises(TimeLimitError):
        progress.tick("the next part")
    _tiny_cap(monkeypatch)
    time.sleep(0.3)
    with pytest.raises(work_clock.WallCapError, match="while measuring contacts"):
        progress.waiting("convex decomposition of a 12-triangle piece")


def test_every_counted_cache_is_registered_and_emptied_in_place():
    """make_task's caches whose misses count units: a name registered twice is a mistake, and
    :func:`work_clock.fresh_memos` empties each one the modules hold."""
    from pr2_assembly.arm_planning import grasp_load, grasps
    from pr2_assembly.authoring import grasp_holds, release_support, rest_poses, squeeze_holds
    from pr2_assembly.model import collision

    held = [grasps._FOUND, grasp_holds._PROPOSALS, grasp_holds._FLUSH, grasp_holds._HELD, grasp_load._PATCHES]
    held += [squeeze_holds._SQUEEZES, rest_poses._SUPPORT, release_support._SAMPLES, collision._shared]
    assert sorted(map(id, held)) == sorted(id(cache) for cache, _lock in work_clock._MEMOS.values())
    with pytest.raises(ValueError, match="registered twice"):
        work_clock.memo("grasps.found")
    grasps._FOUND["key"] = "entry"
    work_clock.fresh_memos()
    assert all(not cache for cache in held)
