"""Which meshes count as the same shape (model/mesh_identity.py): equal below a micrometre,
so that a plan does not hang on the last bits of a float (review of issue 28's carry order)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import trimesh

from pr2_assembly.base_planning import carry
from pr2_assembly.model.mesh_identity import mesh_key


def _leg() -> trimesh.Trimesh:
    return trimesh.creation.box((0.03, 0.03, 0.25))


def _moved(mesh: trimesh.Trimesh, offset) -> trimesh.Trimesh:
    return trimesh.Trimesh(mesh.vertices + offset, mesh.faces, process=False)


def test_meshes_that_differ_in_the_last_bits_have_one_key():
    leg = _leg()
    jitter = np.random.default_rng(0).uniform(-1e-12, 1e-12, leg.vertices.shape)
    assert mesh_key(_moved(leg, jitter)) == mesh_key(leg)
    flat = trimesh.Trimesh([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[0, 1, 2]])
    signed = trimesh.Trimesh([[-0.0, 0.0, -0.0], [1.0, -0.0, 0.0], [0.0, 1.0, 0.0]], [[0, 1, 2]])
    assert mesh_key(signed) == mesh_key(flat)  # -0.0 is 0.0


def test_other_shapes_and_other_faces_have_other_keys():
    leg = _leg()
    assert mesh_key(_moved(leg, 1e-4)) != mesh_key(leg)  # a tenth of a millimetre is another mesh
    assert mesh_key(trimesh.Trimesh(leg.vertices, leg.faces[:, ::-1], process=False)) != mesh_key(leg)


def test_legs_that_differ_in_the_last_bits_are_one_kind_of_part():
    leg = _leg()
    jittered = _moved(leg, np.random.default_rng(1).uniform(-1e-12, 1e-12, leg.vertices.shape))
    parts = {"a": SimpleNamespace(mesh=leg), "b": SimpleNamespace(mesh=jittered)}
    task = SimpleNamespace(part=parts.__getitem__)
    step = lambda name: SimpleNamespace(part=name, approach=(0.0, -1e-9, -1.0))  # noqa: E731
    assert carry.part_kind(task, step("a")) == carry.part_kind(task, step("b"))
