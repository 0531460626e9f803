"""furniture-bench's make_task on ``--resume``: reused only when it would make the same task.

A saved task was reused whatever scene (``worlds/table``, ``worlds/island_table``) or
FurnitureBench files it was made from, since neither is in the code digest; a make_task that
failed only because the cores were busy was saved and never tried again; a worker killed in
make_task left its temporary folder behind. make_task is faked (module level: a forked worker
gets it by name): it records each call and the scene it was given.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from pr2_assembly.authoring import FURNITURE_BENCH_MODELS as MODELS
from pr2_assembly.bench import bench_furniture_bench, sweep
from pr2_assembly.bench.partial import PartialLog
from pr2_assembly.model import PACKAGE_ROOT

FAKE = {"calls": None, "stop": None, "busy": None, "kill": None}  # set by the tests
BUSY = "planning failed: the time budget of 8.00 s was spent (busy cores: 1.9 s of CPU in 8.1 s)"


def fake_make(model: str, _scale: float, out: Path, scene: Path) -> str:
    """make_task faked: the stool and the desk are made (a task.yaml naming the scene's), the
    others fail; ``FAKE["stop"]`` stops, ``FAKE["busy"]`` fails on busy cores, ``FAKE["kill"]``
    SIGKILLs the process that makes that model."""
    if model == FAKE["stop"]:
        raise KeyboardInterrupt
    with open(FAKE["calls"], "a") as calls:
        calls.write(json.dumps([model, str(out), (scene / "task.yaml").read_text()]) + "\n")
    if model == FAKE["kill"]:  # in the middle of make_task: its folder is there
        out.mkdir(parents=True)
        os.kill(os.getpid(), signal.SIGKILL)
    if model == FAKE["busy"]:
        return BUSY
    if model not in ("stool", "desk"):
        return "no"
    out.mkdir(parents=True)
    (out / "task.yaml").write_text(f"name: {model}\nscene: {(scene / 'task.yaml').read_text()[:20]!r}\n")
    return ""


def _calls() -> list[list]:
    path = FAKE["calls"]
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


@pytest.fixture
def inputs(tmp_path, monkeypatch):
    """A copy of the scene and of (a stand-in for) FurnitureBench's files, to edit."""
    scene = tmp_path / "table"
    shutil.copytree(PACKAGE_ROOT / "worlds" / "table", scene)
    files = tmp_path / "fb" / "files" / "furniture_bench"
    files.mkdir(parents=True)
    (files / "config.py").write_text("furniture = {}\n")
    monkeypatch.setenv("PR2_ASSEMBLY_FURNITURE_BENCH", str(tmp_path / "fb"))
    monkeypatch.setattr(bench_furniture_bench, "scene_for", lambda _scale: scene)
    monkeypatch.setattr(bench_furniture_bench, "_make", fake_make)
    monkeypatch.setitem(FAKE, "calls", tmp_path / "calls.txt")
    for key in ("stop", "busy", "kill"):
        monkeypatch.setitem(FAKE, key, None)
    return {"scene": scene / "task.yaml", "files": files / "config.py"}


def _stopped_then_resumed(log: Path, edit=None) -> list[str]:
    """A make_task sweep stopped at the stool (the last model), ``edit()``, then resumed: the
    models whose make_task ran on the resume."""
    FAKE["stop"] = "stool"
    with PartialLog.open(log, {"which": "fb"}, resume=False)[0] as stopped, pytest.raises(KeyboardInterrupt):
        bench_furniture_bench.make_tasks(1.0, sweep.Options(workers=1, partial=stopped))
    FAKE["stop"], FAKE["busy"] = None, None
    if edit is not None:
        edit()
    before = len(_calls())
    with PartialLog.open(log, {"which": "fb"}, resume=True)[0] as resumed:
        bench_furniture_bench.make_tasks(1.0, sweep.Options(workers=1, partial=resumed))
    return [model for model, _out, _scene in _calls()[before:]]


def _append(path: Path, text: str):
    return lambda: path.write_text(path.read_text() + text)


@pytest.mark.parametrize("edited", ["scene", "files"])
def test_a_resume_after_the_scene_or_the_files_changed_makes_every_task_again(tmp_path, inputs, edited):
    ran = _stopped_then_resumed(tmp_path / "fb.partial.jsonl", _append(inputs[edited], "# edited\n"))
    assert sorted(ran) == sorted(MODELS)  # none reused: each was made from the other inputs
    if edited == "scene":  # and made from the edited scene, shipped with the job
        assert all(scene.endswith("# edited\n") for _m, _o, scene in _calls()[-len(MODELS) :])


def test_a_resume_of_the_same_inputs_makes_only_the_task_not_made(tmp_path, inputs):
    assert _stopped_then_resumed(tmp_path / "fb.partial.jsonl") == ["stool"]


def test_a_make_task_failed_on_busy_cores_is_made_again_on_resume(tmp_path, inputs):
    """Failed for the machine's load of the moment: not saved. Failed for the model: saved."""
    FAKE["busy"] = "desk"
    assert _stopped_then_resumed(tmp_path / "fb.partial.jsonl") == ["desk", "stool"]


def test_a_worker_killed_in_make_task_leaves_no_temporary_folder(tmp_path, inputs):
    """Local workers write their tasks under the sweep's own temporary folder, removed by the
    sweep even when a worker dies in make_task (its own cleanup never runs)."""
    FAKE["kill"] = "stool"
    with pytest.raises(BrokenProcessPool):
        bench_furniture_bench.make_tasks(1.0, sweep.Options(workers=2))
    killed = next(Path(out) for model, out, _scene in _calls() if model == "stool")
    assert not killed.exists() and not killed.parents[1].exists()  # the sweep's folder is gone too


def test_a_cluster_s_worker_gets_the_scene_with_the_job_and_makes_the_same_tasks(tmp_path, inputs):
    """On Dask (threads of this process here: the faked make_task is this module's) each job
    carries its scene and the worker writes in its own temporary folder: the same tasks."""
    distributed = pytest.importorskip("distributed")
    local = bench_furniture_bench.make_tasks(1.0, sweep.Options(workers=1))
    with (
        distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = bench_furniture_bench.make_tasks(1.0, sweep.Options(scheduler=client))
    assert remote == local and sorted(remote[1]) == ["desk", "stool"]
    scenes = {scene for _model, _out, scene in _calls()}
    assert scenes == {inputs["scene"].read_text()}
