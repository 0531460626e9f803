"""The simulator's parts collide as the shared solid pieces, each a fitted box or cylinder:
a round top is a disc in ODE, not its bounding box; pins are cylinders; boxes stay boxes."""

from __future__ import annotations

import numpy as np
import ode
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.model.solid_fit import fitted_primitive
from pr2_assembly.model.solids import solid_shapes
from pr2_assembly.simulation import sim_parts as sp


@pytest.fixture(scope="module")
def round_top():
    return load_task(WORLDS / "round_table").part("top")


def _touches(geoms, centre, size: float = 0.02) -> bool:
    probe = ode.GeomBox(None, (size, size, size))
    probe.setPosition(tuple(float(v) for v in centre))
    return any(ode.collide(probe, geom) for geom in geoms)


def test_a_round_top_collides_in_ode_as_a_disc_not_its_bounding_box(round_top):
    world, space = ode.World(), ode.SimpleSpace()
    part = sp.make_part(world, space, round_top)
    radius = float(round_top.mesh.bounds[1, 0])  # 0.15 m
    centre = round_top.initial[:3, 3]
    corner = centre + np.array([0.8, 0.8, 0.0]) * radius  # inside the box, 1.13 r from the axis
    inside = centre + np.array([0.6, 0.6, 0.0]) * radius  # 0.85 r from the axis
    assert not _touches(part.geoms, corner)
    assert _touches(part.geoms, inside)
    box = trimesh.creation.box(round_top.mesh.extents)
    assert box.contains([corner - centre])[0], "the probe is inside the top's bounding box"


def test_the_disc_keeps_the_mass_and_spin_inertia_of_a_disc(round_top):
    (shape,) = solid_shapes(round_top.mesh)
    assert shape.kind == "cylinder" and abs(shape.pose[:3, 2] @ [0, 0, 1]) > 0.999
    radius, length = shape.extents[0] / 2.0, shape.extents[2]
    assert radius == pytest.approx(0.15, abs=1e-4) and length == pytest.approx(0.018, abs=1e-4)
    _shapes, com, inertia = sp.part_mass(round_top)
    np.testing.assert_allclose(com, 0.0, atol=1e-6)
    assert inertia[2, 2] == pytest.approx(0.5 * round_top.mass * radius**2, rel=1e-6)


def test_pins_are_cylinders_and_panels_stay_boxes():
    carcass = load_task(WORLDS / "pinned_shelf").part("carcass")
    kinds = [s.kind for s in solid_shapes(carcass.mesh)]
    assert kinds.count("box") == 4 and kinds.count("cylinder") == 8  # two sides, top, bottom; 8 pins
    prism = trimesh.creation.box((0.3, 0.2, 0.1))
    assert fitted_primitive(prism).kind == "box"  # a square prism is no cylinder


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_cylinder_is_fitted_along_its_own_axis(axis):
    mesh = trimesh.creation.cylinder(radius=0.04, height=0.3, sections=32)
    turn = np.eye(4)[:, [(axis + 2) % 3, axis, (axis + 1) % 3, 3]] if axis != 2 else np.eye(4)
    mesh.apply_transform(turn)
    shape = fitted_primitive(mesh)
    assert shape.kind == "cylinder"
    assert shape.extents == pytest.approx((0.08, 0.08, 0.3), abs=2e-4)
    assert abs(shape.pose[:3, 2] @ turn[:3, 2]) > 0.999
    assert np.all(np.abs(mesh.vertices @ shape.pose[:3, :2]) <= 0.04 + 1e-9)
