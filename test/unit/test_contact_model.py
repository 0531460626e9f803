"""One contact model for the removal sweeps: a touch or a listed overlap blocks only a motion
that deepens it. On real meshes (FurnitureBench's square table, its threaded legs in its
threaded top), upright and upside down, and on a leg exported open that touches the top at one
face."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembled_source import SourcePart
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.task_planning.disassembly import AssemblyModel

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
LEGS = [f"square_table_leg{k}" for k in range(1, 5)]
TOP = "square_table_top"


def _model(sources, upside_down: str, tmp_path) -> AssemblyModel:
    scene = load_task("worlds/table")
    assembled = assembled_model(sources, scene, TOP, upside_down, 1e-3)
    return AssemblyModel(assembled.goal_task(tmp_path / "task")).build()


def _blocked(model: AssemblyModel, name: str, direction) -> set:
    """Bodies that block ``name`` leaving its goal along a world axis."""
    k = next(i for i, d in enumerate(model.directions[name]) if np.allclose(d, direction))
    return set(model.block_parts[name][k]) | set(model.block_obstacles[name][k])


@pytest.fixture(scope="module")
def square_table():
    return furniture_bench_source("square_table")


def test_legs_screwed_into_the_top_leave_along_their_axis_only(square_table, tmp_path):
    model = _model(square_table, "no", tmp_path)  # as FurnitureBench builds it: legs up from the top
    for leg in LEGS:
        assert _blocked(model, leg, (0, 0, 1)) == set()  # out of the hole: separates
        assert TOP in _blocked(model, leg, (0, 0, -1))  # into the top: deepens
        for side in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)):
            assert TOP in _blocked(model, leg, side)  # the thread's wall


def test_upside_down_the_top_lifts_off_its_legs(square_table, tmp_path):
    model = _model(square_table, "yes", tmp_path)  # the top above, legs standing on the work table
    assert _blocked(model, TOP, (0, 0, 1)) == set(LEGS)  # screwed to four legs: it never turns
    model.unturnable[TOP] = frozenset()  # the contacts alone: lifting separates them
    assert model.removal_blockers(model.task.part(TOP), np.array([0.0, 0.0, 1.0])) == set()
    assert set(LEGS) <= _blocked(model, TOP, (0, 0, -1))
    for leg in LEGS:
        assert TOP in _blocked(model, leg, (0, 0, 1))
        assert "work_table" in _blocked(model, leg, (0, 0, -1))


def test_an_open_leg_touching_the_top_at_one_face_is_free_to_lift(square_table, tmp_path):
    top = next(p for p in square_table if p.name == TOP)
    top_high = top.world_mesh(np.eye(4)).bounds[1][2]
    box = trimesh.creation.box((0.02, 0.02, 0.06))
    leg_mesh = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)  # exported open
    assert not leg_mesh.is_watertight
    frame = np.eye(4)
    frame[:3, 3] = (0.0, 0.0, top_high + 0.03)  # the middle of the top, no hole there
    model = _model([top, SourcePart("leg", leg_mesh, frame)], "no", tmp_path)
    assert _blocked(model, "leg", (0, 0, 1)) == set()
    assert TOP in _blocked(model, "leg", (0, 0, -1))
    for side in ((1, 0, 0), (0, 1, 0)):  # sliding on the face keeps the contact as it is
        assert TOP not in _blocked(model, "leg", side)
