"""The convex decomposition's limits (issue 27, scale 4): CoACD's child is capped in CPU time,
not wall time, with a cap that grows with the piece's triangles, and inside make_task its wall
clock is governed by ``--time-limit``'s wall cap (the waiting hook checks the cap, not the work
limit, names the stage and kills the child). At load 8 the life-size stool's seat took 153 s
of wall time and 46 s of CPU, so the old 120 s wall-clock deadline refused a seat an idle
machine decomposes."""

from __future__ import annotations

import logging
import multiprocessing
import resource
import time

import numpy as np
import pytest
from conftest import WORLDS
from test_hostile_inputs import binary_stl
from test_hostile_work_limits import random_strip

from pr2_assembly.authoring import progress as progress_module
from pr2_assembly.authoring.progress import Progress, TimeLimitError, finished, running
from pr2_assembly.model import load_task, solids, work_clock
from pr2_assembly.model.errors import AssemblyError


def _strip(count: int) -> tuple[np.ndarray, np.ndarray]:
    triangles = random_strip(count, seed=7).astype(float)
    return triangles.reshape(-1, 3), np.arange(3 * count).reshape(-1, 3)


def test_a_spinning_child_is_stopped_at_its_cpu_limit(monkeypatch):
    """The kernel ends a child that computes past its CPU limit (RLIMIT_CPU), 2 s here: it
    used at least the limit and not much more (a loaded machine stretches only the wall time)."""
    import coacd

    def spin(mesh, **_options):
        while True:
            pass

    monkeypatch.setattr(coacd, "run_coacd", spin)
    monkeypatch.setattr(solids, "_start_method", lambda: "fork")  # the patch must reach the child
    monkeypatch.setattr(solids, "COACD_CPU_S", 2.0)
    monkeypatch.setattr(solids, "COACD_CPU_S_PER_TRIANGLE", 0.0)
    vertices, faces = _strip(20)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with pytest.raises(AssemblyError, match=r"20-triangle piece ran past 2 s of CPU$"):
        solids._coacd_within_deadline(vertices, faces)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    # the kernel charges the limit on its ticks, rusage counts exact run time: under load they
    # differ by a few tenths (1.78 s measured at a load of 6), so the bounds say only that the
    # child computed for about its limit, not that it was stopped at once or let run on
    assert 1.0 <= cpu_s < 4.0, cpu_s
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize(
    ("soft", "hard", "cap"),
    [(resource.RLIM_INFINITY, resource.RLIM_INFINITY, 121), (resource.RLIM_INFINITY, 60, 59), (30, 60, 30)],
)
def test_the_cpu_cap_stays_below_the_hard_limit_and_a_users_soft_one(monkeypatch, soft, hard, cap):
    """Whole seconds (RLIMIT_CPU's unit), below the hard limit, whose SIGKILL reads as a crash,
    and never above a lower soft limit the user set."""
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (soft, hard))
    assert solids._cpu_cap_s(120.5) == cap


def test_a_child_that_waits_is_not_cut_by_its_cpu_limit(monkeypatch):
    """2 s of wall time with almost no CPU under a 1 s CPU limit: the answer comes back (a
    loaded machine, where the child gets little CPU, is not a failing piece)."""
    import coacd

    def slow_coacd(mesh, **_options):
        time.sleep(2.0)
        return [(np.asarray(mesh.vertices)[:3], np.array([[0, 1, 2]]))]

    monkeypatch.setattr(coacd, "run_coacd", slow_coacd)
    monkeypatch.setattr(solids, "_start_method", lambda: "fork")  # the patch must reach the child
    monkeypatch.setattr(solids, "COACD_CPU_S", 1.0)
    vertices, faces = _strip(20)
    ((corners, _faces),) = solids._coacd_within_deadline(vertices, faces)
    np.testing.assert_allclose(corners, vertices[:3])
    assert multiprocessing.active_children() == []


def test_a_child_that_never_answers_is_stopped_at_its_wall_bound(monkeypatch):
    """A hang uses no CPU, so only the wall bound ends it (outside make_task's time limit)."""
    import coacd

    monkeypatch.setattr(coacd, "run_coacd", lambda mesh, **_options: time.sleep(60.0))
    monkeypatch.setattr(solids, "_start_method", lambda: "fork")  # the patch must reach the child
    monkeypatch.setattr(solids, "COACD_WALL_S", 1.0)
    vertices, faces = _strip(20)
    start = time.monotonic()
    with pytest.raises(AssemblyError, match=r"20-triangle piece got no answer in 1 s$"):
        solids._coacd_within_deadline(vertices, faces)
    assert time.monotonic() - start < 5.0
    assert multiprocessing.active_children() == []


def test_the_child_runs_coacd_on_one_openmp_thread(monkeypatch):
    """RLIMIT_CPU adds up all threads' CPU: on one OpenMP thread the limit means the same on
    any number of cores (lib_coacd links libgomp)."""
    import coacd
    import threadpoolctl

    def counting_coacd(mesh, **_options):
        openmp = [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "openmp"]
        return [(np.full((3, 3), float(max(openmp))), np.array([[0, 1, 2]]))]

    monkeypatch.setattr(coacd, "run_coacd", counting_coacd)
    monkeypatch.setattr(solids, "_start_method", lambda: "fork")  # the patch must reach the child
    vertices, faces = _strip(20)
    ((corners, _faces),) = solids._coacd_within_deadline(vertices, faces)
    assert corners[0, 0] == 1.0
    assert any("libgomp" in i["filepath"] for i in threadpoolctl.threadpool_info())  # coacd's own


def _wall_cap_of(monkeypatch, cap_s: float) -> None:
    """make_task's wall cap (:func:`.progress.cap_for` of its limit) ``cap_s`` whatever the limit."""
    monkeypatch.setattr(progress_module, "CAP_MIN_S", cap_s)
    monkeypatch.setattr(progress_module, "CAP_FACTOR", 0.0)


def test_make_tasks_wall_cap_stops_a_decomposition_and_names_the_stage(monkeypatch, caplog):
    """A decomposition's work is in its child, uncounted by make_task's work limit: the limit's
    wall cap stops it (branch mtclock)."""
    monkeypatch.setattr(progress_module, "HEARTBEAT_S", 0.0)
    _wall_cap_of(monkeypatch, 1.5)
    vertices, faces = _strip(600)  # CoACD cuts this tangle for far longer than the cap
    progress = Progress(limit_s=120.0)
    token = running(progress)
    start = time.monotonic()
    try:
        progress.stage("writing and task planning the laid-out task")
        logged = caplog.at_level(logging.INFO, logger="pr2_assembly.make_task")
        with logged, pytest.raises(work_clock.WallCapError) as info:
            solids._coacd_within_deadline(vertices, faces)
    finally:
        finished(token)
    assert time.monotonic() - start < 10.0
    cap = "wall-clock safety cap: make_task ran past 1.5 s of wall time while writing and task planning"
    assert str(info.value).startswith(cap), info.value
    assert "convex decomposition of a 600-triangle piece" in caplog.text  # the heartbeat names it
    assert multiprocessing.active_children() == []  # the child is killed and reaped
    assert solids.WAITING_HOOK.get() is None  # outside make_task no hook is left behind


def test_a_time_limit_inside_load_task_is_not_blamed_on_a_mesh(world_copy, monkeypatch, tmp_path):
    """load_task inside make_task decomposes the task's meshes under its --time-limit: the
    limit's error names the stage, not a mesh (no TaskFileError around it)."""
    folder, data, save = world_copy("three_blocks")
    binary_stl(folder / "meshes" / "strip.stl", random_strip(600, seed=7))
    data["parts"][0]["mesh"] = "meshes/strip.stl"
    monkeypatch.setenv("PR2_ASSEMBLY_CACHE", str(tmp_path / "cache"))  # nothing decomposed before
    _wall_cap_of(monkeypatch, 0.5)
    progress = Progress(limit_s=0.5)
    token = running(progress)
    try:
        progress.stage("loading the laid-out task")
        with pytest.raises(work_clock.WallCapError) as info:  # the hook checks only the cap
            load_task(save())
    finally:
        finished(token)
    message = str(info.value)
    assert " while loading the laid-out task (--time-limit" in message, message
    assert "\n" not in message and "strip.stl" not in message
    assert multiprocessing.active_children() == []


def test_a_time_limit_while_building_a_state_world_is_not_blamed_on_a_mesh(monkeypatch):
    """The same for the loader's collision check (task_checks.state_world)."""
    from pr2_assembly.model import task_checks

    task = load_task(WORLDS / "three_blocks")

    def out_of_time(*_args):
        raise TimeLimitError("time limit of 1 s reached while loading the laid-out task")

    monkeypatch.setattr(task_checks.CollisionWorld, "add", out_of_time)
    with pytest.raises(TimeLimitError, match=r"^time limit of 1 s reached while loading"):
        task_checks.state_world(task, "goal")
