"""Work limits and the other doors (issue 23 items 7, 8, 11): CoACD past its deadline, control
characters in a task folder name, make_task's and assemble's hostile input in a 1 GiB child
(one line, no output), and a planner's call gate answering BUSY."""

from __future__ import annotations

import re
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
from test_hostile_inputs import CASES, binary_stl, block_triangles, hostile_folders, limit_memory

from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode, TaskFileError

__all__ = ["hostile_folders"]  # the fixture, shared with test_hostile_inputs


# ----------------------------------------------------------------------------- work limits


def random_strip(count: int, seed: int) -> np.ndarray:
    """``count`` triangles (N, 3, 3) of a strip through random points: each shares an edge with
    the next, so it is no soup, but its surface is a tangle that CoACD cuts for a long time."""
    points = np.random.default_rng(seed).uniform(-0.03, 0.03, (count + 2, 3))
    return np.stack([points[:-2], points[1:-1], points[2:]], axis=1).astype("<f4")


def test_a_decomposition_past_its_deadline_is_killed_and_names_the_part(world_copy, monkeypatch, tmp_path):
    import multiprocessing

    from pr2_assembly.model import solids

    folder, data, save = world_copy("three_blocks")
    binary_stl(folder / "meshes" / "strip.stl", random_strip(600, seed=7))
    data["parts"][0]["mesh"] = "meshes/strip.stl"
    monkeypatch.setattr(solids, "COACD_CPU_S", 1.0)  # of the child's CPU (RLIMIT_CPU: whole s)
    monkeypatch.setattr(solids, "COACD_CPU_S_PER_TRIANGLE", 0.0)
    monkeypatch.setenv("PR2_ASSEMBLY_CACHE", str(tmp_path / "cache"))  # nothing decomposed before
    start = time.monotonic()
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    assert time.monotonic() - start < 30.0  # 1 s of CPU, however loaded the machine
    message = str(info.value)
    assert message.startswith("meshes/strip.stl: parts[block_a].mesh: convex decomposition of a "), message
    assert message.endswith("-triangle piece ran past 1 s of CPU")
    assert info.value.code == ErrorCode.INVALID_MESH
    assert multiprocessing.active_children() == []  # the child is killed and reaped


def test_the_decomposition_runs_in_a_child_and_returns_its_pieces(monkeypatch):
    """CoACD itself is patched (a fork inherits the patch, so the fork is asked for even if
    earlier tests left threads running): its pieces come back unchanged, from another process."""
    import os

    import coacd

    from pr2_assembly.model import solids

    def fake_coacd(mesh, **options):
        assert options["seed"] == solids.COACD_SEED and options["threshold"] == solids.COACD_THRESHOLD
        corners = np.asarray(mesh.vertices)[:4] + os.getpid()  # marks the process that ran it
        return [(corners, np.array([[0, 1, 2], [0, 2, 3]]))]

    monkeypatch.setattr(coacd, "run_coacd", fake_coacd)
    monkeypatch.setattr(solids, "_start_method", lambda: "fork")  # the patch must reach the child
    vertices = np.random.default_rng(3).uniform(size=(8, 3))
    parts = solids._coacd_within_deadline(vertices, np.array([[0, 1, 2]] * 4))
    ((corners, faces),) = parts
    assert faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    child_pid = corners[0, 0] - vertices[0, 0]
    assert round(child_pid) != os.getpid()
    np.testing.assert_allclose(corners - round(child_pid), vertices[:4], atol=1e-9)


@pytest.mark.parametrize("spec", ["worlds/three\x00blocks", "worlds/\nthree_blocks"])
def test_a_task_folder_name_with_a_control_character_is_one_line(spec):
    from pr2_assembly.model import resolve_task_folder

    for load in (resolve_task_folder, load_task):
        with pytest.raises(TaskFileError, match=r"^task_dir: control character") as info:
            load(spec)
        assert "\n" not in str(info.value)


def _alias_bomb_text() -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]
    return "\n".join(lines) + "\nparts: *a8\n"


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        (_alias_bomb_text(), r"expands to [\d,]+ values \(aliases\)"),
        ('parts:\n- {name: "leg\\0", mesh: leg.stl, pose: [0, 0, 0, 0, 0, 0]}\n', r"control character"),
        ("parts:\n- {name: leg, mesh: leg.stl, pose: [1e308, 0, 0, 0, 0, 0]}\n", r"1e\+308 is beyond"),
    ],
)
def test_make_task_refuses_a_hostile_assembled_yaml_and_writes_nothing(tmp_path, source, expected):
    (tmp_path / "model.yaml").write_text(source)
    binary_stl(tmp_path / "leg.stl", block_triangles())
    out = tmp_path / "out"
    code = "import sys; from pr2_assembly.cli.make_task import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run(
        [sys.executable, "-c", code, "--assembled", str(tmp_path / "model.yaml"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit_memory,
    )
    assert run.returncode == 1 and "Traceback" not in run.stderr, run.stderr[-2000:]
    progress = re.compile(r"make_task: \[ *[\d.]+ s\] ")  # make_task's progress lines come first
    errors = [line for line in run.stderr.splitlines() if not progress.match(line)]
    assert len(errors) == 1 and errors[0].startswith("error: make_task: ") and re.search(expected, errors[0])
    assert not out.exists()


@pytest.mark.parametrize("case", ["goal_1e308", "no_parts"])  # segfaulted; a 43-line traceback
def test_assemble_refuses_a_hostile_folder_before_writing_anything(hostile_folders, tmp_path, case):
    """assemble's exit for unusable input is 2 (README; 1 is a run that failed)."""
    out = tmp_path / "out"
    code = "import sys; from pr2_assembly.cli.assemble import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run(
        [sys.executable, "-c", code, "--task", str(hostile_folders[case]), "--out", str(out), "--no-images"],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit_memory,
    )
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr[-2000:]
    errors = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and re.search(CASES[case][1], errors[0]), run.stderr
    assert not out.exists()


# ----------------------------------------------------------------------------- busy nodes


def test_a_call_beyond_the_queue_is_answered_busy_at_once_and_the_gate_reopens():
    """1 running + 1 queued: a third call gets BUSY without waiting; once both end, calls run."""
    import threading

    from pr2_assembly.srv import PlanTaskResponse

    from pr2_assembly.ros.responses import CallGate, service_handler

    release, started = threading.Event(), threading.Semaphore(0)

    def plan(request):
        started.release()
        release.wait(10.0)
        return PlanTaskResponse(success=True, message="planned")

    gate = CallGate(max_active=1, max_queued=1)
    handle = service_handler(PlanTaskResponse, gate)(plan)
    answers = []
    threads = [threading.Thread(target=lambda: answers.append(handle(None))) for _ in range(2)]
    for thread in threads:
        thread.start()
    assert started.acquire(timeout=5.0)  # one runs, the other waits for its slot
    deadline = time.monotonic() + 5.0
    while gate._admitted < 2 and time.monotonic() < deadline:  # the second admitted, not yet queued
        time.sleep(0.01)
    assert gate._admitted == 2
    start = time.monotonic()
    busy = handle(None)
    assert time.monotonic() - start < 0.5
    assert (
        not busy.success and busy.error_code == ErrorCode.BUSY and busy.message.startswith("busy: 1 call(s)")
    )
    release.set()
    for thread in threads:
        thread.join(5.0)
    assert [a.success for a in answers] == [True, True]
    assert handle(None).success


def test_a_node_keeps_only_its_most_recent_tasks(world_copy):
    """A node asked for task after task keeps the last ``size`` loaded, not every one."""
    from pr2_assembly.ros.node_utils import TaskCache

    folders = []
    for k in range(3):
        folder, _data, _save = world_copy("three_blocks")
        folders.append(folder.rename(folder.with_name(f"copy{k}")))
    cache = TaskCache(size=2)
    first = cache.load(str(folders[0]))
    assert cache.load(str(folders[0])) is first  # cached
    cache.load(str(folders[1]))
    cache.load(str(folders[2]))
    assert len(cache._tasks) == 2 and cache.load(str(folders[0])) is not first  # dropped, loaded anew


def test_a_decomposition_from_a_threaded_process_runs_in_a_clean_child():
    """With other threads running (a node's service handlers) the child does not come from a
    fork of this process, whose locks another thread may hold; it still returns CoACD's pieces."""
    import threading

    from pr2_assembly.model import solids

    mesh = trimesh.util.concatenate(  # an L of two boxes: concave, so CoACD has work to do
        [trimesh.creation.box((0.1, 0.02, 0.02)), trimesh.creation.box((0.02, 0.1, 0.02))]
    )
    found, methods = [], []

    def decompose():
        methods.append(solids._start_method())
        found.extend(solids._coacd_within_deadline(np.asarray(mesh.vertices), np.asarray(mesh.faces)))

    worker = threading.Thread(target=decompose)
    worker.start()
    worker.join(120.0)
    assert methods == ["forkserver"] and found
    hull_points = np.vstack([v for v, _f in found])
    assert np.all(hull_points >= mesh.bounds[0] - 2e-3) and np.all(hull_points <= mesh.bounds[1] + 2e-3)
