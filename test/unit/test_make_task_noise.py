"""make_task's choices do not hang on float noise: the quantised sort keys, and a kit model whose
every vertex is moved by up to 1e-14 m (another CPU's rounding, far below what matters) giving its
committed world."""

from __future__ import annotations

import numpy as np
import trimesh
from conftest import WORLDS
from world_meaning import assert_same_world

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring.task_writer import pose_list
from pr2_assembly.model.ordering import banded, clean, quantised
from pr2_assembly.scenes import KIT_BASE, KIT_SCENE, KIT_SEED

NOISE_M = 1e-14


def test_values_that_differ_by_float_noise_sort_as_ties():
    legs = [0.1 + 3e-17, 0.1, 0.1 - 2e-17, 0.1 + 1e-16]
    assert len({quantised(v) for v in legs}) == 1
    names = ["leg_1", "leg_2", "leg_3", "leg_4"]
    assert sorted(names, key=lambda n: quantised(legs[names.index(n)])) == names  # the names' order
    assert quantised([0.5, -1e-17]) == (500_000_000, 0)
    assert quantised(0.1) < quantised(0.1 + 2e-9)  # a real difference still counts


def test_a_band_edge_falls_on_one_side_whatever_the_noise():
    assert {banded(0.05 + e, 0.1) for e in (-1e-16, 0.0, 1e-16)} == {1}  # half up, in integers
    assert banded(0.049, 0.1) == 0 and banded(0.151, 0.1) == 2
    assert banded(np.pi / 2 + 1e-15, np.pi / 4) == banded(np.pi / 2 - 1e-15, np.pi / 4) == 2


def test_written_numbers_have_no_negative_zero_and_one_sign_for_pi():
    assert repr(clean(-1e-12)) == "0.0" and clean(0.1234567894) == 0.123456789
    turned = np.diag([1.0, -1.0, -1.0, 1.0])  # pi about x: scipy may say pi or -pi
    for roll in (np.pi, -np.pi, np.pi - 1e-15, -np.pi + 1e-15):
        pose = turned.copy()
        pose[1:3, 1:3] = [[np.cos(roll), -np.sin(roll)], [np.sin(roll), np.cos(roll)]]
        assert pose_list(pose)[3] == round(np.pi, 9)


def _noisy_copy(assembled, folder, noise: float):
    """The assembled model's meshes as OBJ files (full double precision) in ``folder``, every
    vertex moved by a seeded random offset of up to ``noise`` (m)."""
    folder.mkdir(parents=True)
    rng = np.random.default_rng(7)
    for path in sorted(assembled.glob("*.stl")):
        mesh = trimesh.load(path)
        vertices = mesh.vertices + rng.uniform(-noise, noise, mesh.vertices.shape)
        lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
        (folder / f"{path.stem}.obj").write_text("\n".join(lines) + "\n")
    return folder


def test_a_kit_model_moved_by_float_noise_gives_its_committed_world(tmp_path):
    model = "side_table"  # four equal legs standing on square ends, mirror grasps (both failed)
    committed = WORLDS / f"kit_{model}"
    source = _noisy_copy(committed / "assembled", tmp_path / "assembled", NOISE_M)
    scene, base = WORLDS / KIT_SCENE.get(model, "table"), KIT_BASE.get(model)
    make_task(source, tmp_path / committed.name, scene=scene, base=base, seed=KIT_SEED)
    assert_same_world(tmp_path / committed.name, committed, with_name=True)
