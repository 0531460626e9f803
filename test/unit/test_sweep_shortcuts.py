"""The task planner's sweep shortcuts keep its answers: a thread's off-axis ways are not swept
(its partner blocks them anyway), and probes and worlds share FCL geometries by mesh content
unless two bodies have the same mesh. Both give the blocker sets of the full, unshared sweeps, on
a real FurnitureBench pair (a threaded square-table leg in its top) and on shipped worlds."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembled_source import SourcePart
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.task_planning import disassembly
from pr2_assembly.task_planning.disassembly import AssemblyModel

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
TOP, LEG = "square_table_top", "square_table_leg1"


def _graph(model: AssemblyModel) -> dict:
    """``{part: [blocking parts | obstacles per direction]}`` as sets."""
    return {
        name: [set(p) | set(o) for p, o in zip(model.block_parts[name], model.block_obstacles[name])]
        for name in sorted(model.block_parts)
    }


def _every_body_unshared(monkeypatch) -> None:
    """Give every probe and world body its own FCL geometries (the planner before sharing)."""
    monkeypatch.setattr(disassembly, "_twins", lambda surfaces: set(surfaces))


@pytest.fixture(scope="module")
def leg_in_top(tmp_path_factory):
    """The square table's top and one threaded leg at their goal (a screw along the leg's axis)."""
    sources = [p for p in furniture_bench_source("square_table") if p.name in (TOP, LEG)]
    scene = load_task(WORLDS / "table")
    return assembled_model(sources, scene, TOP, "no", 1e-3).goal_task(tmp_path_factory.mktemp("pair"))


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_a_threaded_leg_gets_the_same_blockers_with_its_off_axis_sweeps_skipped(leg_in_top):
    model = AssemblyModel(leg_in_top).build()
    assert model.threads[LEG], "the pair must be screwed for the shortcut to matter"
    for name in (LEG, TOP):
        part = leg_in_top.part(name)
        for k, direction in enumerate(model.directions[name]):
            full = model.removal_blockers(part, direction, skip_decided=False)
            assert model.removal_blockers(part, direction) == full, (name, direction)
            assert set(model.block_parts[name][k]) | set(model.block_obstacles[name][k]) == full
    up = next(k for k, d in enumerate(model.directions[LEG]) if np.allclose(d, (0, 0, 1)))
    assert _graph(model)[LEG][up] == set()  # out of its thread
    assert all(TOP in hits for k, hits in enumerate(_graph(model)[LEG]) if k != up)


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
def test_shared_geometries_give_the_same_blocking_graph_on_a_real_pair(leg_in_top, monkeypatch):
    shared = _graph(AssemblyModel(leg_in_top).build())
    _every_body_unshared(monkeypatch)
    assert _graph(AssemblyModel(leg_in_top).build()) == shared


@pytest.mark.parametrize("world", ["kit_stool", "screwed_table"])
def test_shared_geometries_give_the_same_blocking_graph_on_a_shipped_world(world, monkeypatch):
    task = load_task(WORLDS / world)
    shared = AssemblyModel(task).build()
    for part in task.parts:  # no threads here: the shortcut must be a no-op
        for direction in shared.directions[part.name]:
            assert shared.removal_blockers(part, direction) == shared.removal_blockers(
                part, direction, skip_decided=False
            )
    _every_body_unshared(monkeypatch)
    assert _graph(AssemblyModel(task).build()) == _graph(shared)


def test_twin_meshes_keep_their_own_geometries_and_still_block_each_other(tmp_path):
    """Two identical open boards turned 30 deg, face to face (offset so that no other faces are
    coplanar): pushing one into the other deepens their contact. Shared geometries would make
    the world's board look like the probe itself, and the push would be found free."""
    box = trimesh.creation.box((0.02, 0.06, 0.06))
    board = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)  # exported open
    turn = trimesh.transformations.rotation_matrix(np.radians(30.0), (0, 0, 1))
    across = turn[:3, 0]
    frames = []
    for k in range(2):
        frame = turn.copy()
        frame[:3, 3] = (0.0, 0.0, 0.03) + k * (0.02 * across + 0.01 * turn[:3, 1] + (0, 0, 0.01))
        frames.append(frame)
    sources = [SourcePart(f"board{k}", board.copy(), frames[k]) for k in range(2)]
    task = assembled_model(sources, load_task(WORLDS / "table"), None, "no", 1e-3).goal_task(tmp_path / "t")
    model = AssemblyModel(task).build()
    assert model._twins == {"board0", "board1"}
    assert "board1" in model.removal_blockers(task.part("board0"), across)
    assert "board1" not in model.removal_blockers(task.part("board0"), -across)
