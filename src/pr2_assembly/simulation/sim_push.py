"""How deep two pieces overlap where a part pushed home ends: at its goal, beside its mate now.

A part let go short of its goal (``Simulation.pushed``) meets the parts it mates with under a
give (:func:`.sim_contacts.pushed_contacts`): a contact that holds it up counts only past the
depth its two pieces had when the push began or will have at the goal, whichever is deeper. The
depth at the goal is measured here, on a copy of the pushed part's piece placed where that piece
lies when the part is at its goal relative to the mate's pose now (the mate may have moved).
Units: m; poses are 4x4 world arrays.
"""

from __future__ import annotations

import numpy as np
import ode

from pr2_assembly.model.geometry import invert


def depth_at_goal(sim, piece, mate_piece) -> float:
    """The deepest ODE contact (m, 0 when apart) between ``piece`` (a geom of the part pushed
    home) moved to where it lies with that part at its goal relative to the mate's current pose,
    and ``mate_piece`` (a geom of the mate) where it is."""
    part, mate = sim.parts[piece.owner], sim.parts[mate_piece.owner]
    target = mate.pose() @ invert(mate.goal) @ part.goal  # the part's goal beside the mate now
    moved = target @ invert(part.pose()) @ _pose(piece)
    probe = _copy(piece)
    probe.setPosition(moved[:3, 3].tolist())
    probe.setRotation(moved[:3, :3].reshape(9).tolist())
    return max([0.0, *(c.getContactGeomParams()[2] for c in ode.collide(probe, mate_piece))])


def _copy(geom):
    """An unplaced geom (in no space) of ``geom``'s box or cylinder."""
    if isinstance(geom, ode.GeomBox):
        return ode.GeomBox(None, geom.getLengths())
    if isinstance(geom, ode.GeomCylinder):
        return ode.GeomCylinder(None, *geom.getParams())
    raise ValueError(f"a pushed part's piece is a box or a cylinder, not {type(geom).__name__}")


def _pose(geom) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = np.reshape(geom.getRotation(), (3, 3))
    pose[:3, 3] = geom.getPosition()
    return pose
