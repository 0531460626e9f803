"""A robot link against a fitted piece of a part: a contact only where the exact triangles are.

On FurnitureBench's lamp (0.1), CoACD's convex pieces of the hood, a 4 mm cone, become boxes and
slabs whose corners stand outside the shell. The arm planner plans the open fingers past the
shell's outside against its exact triangles; in the simulator a finger landed on such a corner
and tipped the hood 20 deg before the hand closed (bench furniture-bench, lamp seed 4: the hood
then hit the bulb in its carry and fell). A link's contacts with a fitted piece now count only
where the link touches the part's exact triangles (:func:`sim_contacts.link_play`)."""

from __future__ import annotations

import types

import numpy as np
import ode
import pytest

from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.shapes import Piece
from pr2_assembly.model.solids import solid_shapes
from pr2_assembly.simulation import sim_shapes
from pr2_assembly.simulation.held_surfaces import HeldSurfaces
from pr2_assembly.simulation.sim_contacts import geom_pose, link_play

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
HOOD = "lamp_hood"
TIP = types.SimpleNamespace(kind="box", size=(0.002, 0.002, 0.002))  # a finger's corner, 2 mm


@pytest.fixture(scope="module")
def hood():
    source = next(s for s in furniture_bench_source("lamp") if s.name == HOOD)
    return types.SimpleNamespace(name=HOOD, mesh=source.world_mesh(np.eye(4)))


def _at(position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = position
    return pose


def _tip_touches_mesh(mesh, pose: np.ndarray) -> bool:
    world = CollisionWorld()
    world.add("part", mesh, np.eye(4))
    return world.collides(CollisionBody([Piece("box", np.eye(4), np.asarray(TIP.size))], pose))


def _corner_outside(hood) -> np.ndarray:
    """A fingertip pose (hood frame) inside a fitted piece of the hood, clear of its triangles."""
    for piece in solid_shapes(hood.mesh):
        if piece.kind != "box" or not piece.fitted:
            continue
        half = piece.extents / 2.0
        for corner in np.array(np.meshgrid(*[[-1, 1]] * 3)).T.reshape(-1, 3):
            inside = piece.pose @ np.append(corner * (half - 1.5e-3), 1.0)  # just inside the corner
            if not _tip_touches_mesh(hood.mesh, _at(inside[:3])):
                return _at(inside[:3])
    raise AssertionError("no fitted corner of the hood stands clear of its shell")


def test_a_fitted_corner_of_the_hood_stands_outside_its_shell(hood):
    pose = _corner_outside(hood)
    surfaces = HeldSurfaces(types.SimpleNamespace(parts=[hood], contacts=None), [])
    assert not surfaces.link_meets(HOOD, np.eye(4), TIP, pose)
    on_shell = _at(hood.mesh.vertices[0])  # a fingertip on a vertex of the shell touches it
    assert surfaces.link_meets(HOOD, np.eye(4), TIP, on_shell)


def _geoms(hood, tip_pose: np.ndarray):
    tip = ode.GeomBox(None, TIP.size)
    tip.setPosition(tuple(tip_pose[:3, 3]))
    tip.setRotation(tuple(tip_pose[:3, :3].ravel()))
    tip.side, tip.primitive = "left", TIP
    pieces = []
    for piece in solid_shapes(hood.mesh):
        geom = sim_shapes.geom(piece, None)
        geom.setPosition(tuple(piece.pose[:3, 3]))
        geom.setRotation(tuple(piece.pose[:3, :3].ravel()))
        geom.owner = HOOD
        pieces.append(geom)
    return tip, pieces


def test_the_simulator_drops_a_fingers_contacts_with_a_fitted_corner_only(hood):
    part = types.SimpleNamespace(name=HOOD, pose=lambda: np.eye(4))
    surfaces = HeldSurfaces(types.SimpleNamespace(parts=[hood], contacts=None), [])
    sim = types.SimpleNamespace(parts={HOOD: part}, contact_rules=types.SimpleNamespace(surfaces=surfaces))
    tip, pieces = _geoms(hood, _corner_outside(hood))
    found = [(g, ode.collide(tip, g)) for g in pieces]
    assert any(contacts for _g, contacts in found)  # ODE alone: the finger stands on the corner
    assert all(link_play(sim, tip, g, contacts) == [] for g, contacts in found)
    tip, pieces = _geoms(hood, _at(hood.mesh.vertices[0]))
    kept = [link_play(sim, tip, g, ode.collide(tip, g)) for g in pieces]
    assert any(kept)  # on the shell itself the pieces' contacts stay
    assert np.allclose(geom_pose(tip)[:3, 3], hood.mesh.vertices[0])


def test_a_hand_pressing_the_part_in_a_squeeze_keeps_the_fitted_pieces_contacts(hood):
    """A squeeze's fingertips stand at the exact face, where the exact-triangle test flickers:
    the hand pressing the part (``sim.pads``, :mod:`sim_squeeze`) keeps them; the other does not."""
    part = types.SimpleNamespace(name=HOOD, pose=lambda: np.eye(4))
    surfaces = HeldSurfaces(types.SimpleNamespace(parts=[hood], contacts=None), [])
    rules = types.SimpleNamespace(surfaces=surfaces)
    tip, pieces = _geoms(hood, _corner_outside(hood))
    found = [(g, ode.collide(tip, g)) for g in pieces]
    for pads, kept in (({"left": (HOOD, None)}, True), ({"right": (HOOD, None)}, False)):
        sim = types.SimpleNamespace(parts={HOOD: part}, contact_rules=rules, pads=pads)
        assert any(link_play(sim, tip, g, contacts) for g, contacts in found) == kept
