"""ODE geoms, masses and inertias of the shared solid pieces (box and cylinder).

Debian's PyODE is built without trimesh support (``ode.GeomTriMesh`` raises "Trimesh support is
disabled") and has no convex geom, so the simulator collides a mesh as the pieces of
:func:`pr2_assembly.model.solids.solid_shapes`, which are boxes and cylinders already: this module
only maps one such piece to an ``ode.Geom`` and its inertia; it makes no shape decisions of its
own. Units: m, kg; poses are 4x4 arrays in the mesh frame; a cylinder's axis is its local z.
"""

from __future__ import annotations

import numpy as np
import ode

from pr2_assembly.model.shapes import Piece


def inertia(piece: Piece, mass: float) -> np.ndarray:
    """Inertia (3, 3) of the solid box or cylinder ``piece`` about its centre, mesh-frame axes."""
    if piece.kind == "box":
        x, y, z = np.asarray(piece.extents, float) ** 2
        local = mass / 12.0 * np.diag([y + z, x + z, x + y])
    else:
        r, h = _cylinder_size(piece)
        side = mass * (3.0 * r**2 + h**2) / 12.0
        local = np.diag([side, side, 0.5 * mass * r**2])
    rotation = piece.pose[:3, :3]
    return rotation @ local @ rotation.T


def geom(piece: Piece, space):
    """An ODE geom of the box or cylinder ``piece`` (unplaced), marked ``fitted`` for
    :mod:`sim_contacts` (it stands for a CoACD convex piece, not an exact box of the mesh)."""
    if piece.kind == "box":
        made = ode.GeomBox(space, tuple(float(v) for v in piece.extents))
    elif piece.kind == "cylinder":
        made = ode.GeomCylinder(space, *_cylinder_size(piece))
    else:
        raise ValueError(f"ODE has no geom for a {piece.kind!r} piece: use solid_shapes' pieces")
    made.fitted = piece.fitted
    return made


def _cylinder_size(piece: Piece) -> tuple[float, float]:
    """(radius, length) of a cylinder piece."""
    return float(piece.extents[0]) / 2.0, float(piece.extents[2])
