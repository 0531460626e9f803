"""The furniture kit: real-shaped assembled models, and make_task reproduces each kit world."""

from __future__ import annotations

import pytest
import trimesh
from conftest import WORLDS
from world_meaning import assert_same_world

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring.assembled_contacts import pair_contacts
from pr2_assembly.model import load_task
from pr2_assembly.scenes import KIT, KIT_BASE, KIT_DENSITY, KIT_SCENE, KIT_SEED
from pr2_assembly.scenes.furniture_kit import write_assembled


@pytest.mark.parametrize("model", sorted(KIT))
def test_kit_models_are_real_shaped_and_touch_at_their_joints(model):
    parts = KIT[model]()
    assert 3 <= len(parts) <= 8
    contacts = pair_contacts(parts, 1e-3)
    touching = {name for c in contacts for name in c.parts}
    assert touching == set(parts)  # every part is joined to another
    assert all(c.gap_m <= 1e-3 for c in contacts)


def test_kit_has_open_exports_holes_and_hollow_parts():
    open_meshes = [name for m in KIT for name, mesh in KIT[m]().items() if not mesh.is_watertight]
    assert len(open_meshes) >= 5
    frame = KIT["chair"]()["frame_left"]
    assert len(frame.split(only_watertight=False)) == 4  # two uprights, two rails: a hollow frame
    front = KIT["drawer_box"]()["front"]
    assert front.volume < 0.99 * front.bounding_box.volume  # drilled for the dowels


@pytest.mark.parametrize("model", sorted(KIT))
def test_make_task_reproduces_each_kit_world(model, tmp_path):
    folder = WORLDS / f"kit_{model}"
    source = write_assembled(KIT[model](), tmp_path / "assembled", KIT_DENSITY.get(model))
    committed = folder / "assembled" / source.relative_to(tmp_path / "assembled")
    for mesh_file in sorted((folder / "assembled").glob("*.stl")):  # the committed source is current
        fresh = tmp_path / "assembled" / mesh_file.name
        assert trimesh.load(mesh_file).vertices.shape == trimesh.load(fresh).vertices.shape
    out = tmp_path / f"kit_{model}"
    scene = WORLDS / KIT_SCENE.get(model, "table")
    # no wall-clock limit: this checks what make_task writes, not how fast (bench/ measures that;
    # the tv_bench's 145 push-release checks take 110-150 s on this 2-core machine)
    options = {"base": KIT_BASE.get(model), "seed": KIT_SEED, "time_limit_s": None}
    task, _ = make_task(committed, out, scene=scene, **options)
    assert_same_world(out, folder, with_name=True)  # by meaning: another CPU's float noise passes
    assert {p.name for p in load_task(folder).parts} == {p.name for p in task.parts}
