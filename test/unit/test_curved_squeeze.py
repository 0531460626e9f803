"""A round part is squeezed at two opposite points of its curved surface (issue 27, scale 4):
FurnitureBench's round-table leg at life size, a 17 cm column between two threads, has no pair
of flat faces (its hull is strips a few millimetres wide), so before it had no squeeze at all.
Now each pad presses where the exact surface faces along a line through (or beside) the centre
of mass, and both arms carry the column in ODE."""

from __future__ import annotations

import numpy as np
import pytest
from test_squeeze_sim import SIDES, _squeeze_and_carry, squeezed_on_table

from pr2_assembly.arm_planning import squeeze_carries, squeeze_proposals
from pr2_assembly.arm_planning.squeeze import PARALLEL_COS
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model.solids import solid_centre_of_mass

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
UPRIGHT = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # the leg's y up


def _leg(scale: float):
    return next(s for s in furniture_bench_source("round_table", scale) if s.name == "round_table_leg").mesh


@pytest.fixture(scope="module")
def column():
    mesh = _leg(4.0)
    return mesh, squeeze_proposals(mesh)


def test_the_life_size_column_is_squeezed_across_its_round_side(column):
    mesh, squeezes = column
    assert len(squeezes) >= 4  # two axes at least, each with both fingertip rolls
    axes = np.array([s.normals[0] for s in squeezes])
    assert np.all(np.abs(axes[:, 1]) < 0.05)  # across the column (its axis is the part's y)
    assert abs(float(axes[0] @ axes[2])) < 0.5  # the next axis presses from another side
    com = solid_centre_of_mass(mesh)
    for squeeze in squeezes:
        assert squeeze.normals[0] @ squeeze.normals[1] < -PARALLEL_COS
        assert 0.165 < squeeze.width < 0.171  # the column's 17 cm diameter
        assert abs(squeeze.offset @ squeeze.normals[0]) < 1e-9  # the offset lies across the axis
        line = squeeze.points[1] - squeeze.points[0]
        np.testing.assert_allclose(np.cross(line / np.linalg.norm(line), squeeze.normals[0]), 0, atol=1e-6)
        # each pad on the exact surface, facing along the axis, the outermost point along it
        _closest, distance, triangles = mesh.nearest.on_surface(squeeze.points)
        assert distance.max() < 1e-6
        assert np.all(np.einsum("ij,ij->i", mesh.face_normals[triangles], squeeze.normals) > PARALLEL_COS)
        for point, normal in zip(squeeze.points, squeeze.normals):
            assert np.max(mesh.vertices @ normal) - point @ normal < 1e-3
        assert np.linalg.norm(squeeze.points.mean(axis=0) - squeeze.offset - com) < 0.09


def test_the_column_hangs_upright_in_its_squeeze(column):
    _mesh, squeezes = column
    level = [s for s in squeezes if abs((UPRIGHT @ s.normals[0])[2]) < 0.05]
    assert level and all(squeeze_carries(s, 3.1, 0.7, UPRIGHT[None]) for s in level)


def test_at_the_kits_size_the_column_fits_the_jaws():
    assert squeeze_proposals(_leg(1.0)) == ()  # 4.25 cm: a pinch, no squeeze


def test_both_arms_carry_the_squeezed_column_in_ode():
    setup = squeezed_on_table("round_table", "round_table_leg", turn=True)
    assert set(setup[2]) == set(SIDES)
    result, errors, final, start = _squeeze_and_carry(setup, spin=True)
    assert result.success, result.message
    assert len(errors) > 50
    assert errors[:, 0].max() < 0.005 and errors[:, 1].max() < 0.03  # m, rad over the whole carry
    np.testing.assert_allclose(final[:3, 3] - start[:3, 3], (-0.15, 0.2, 0.1), atol=0.008)
