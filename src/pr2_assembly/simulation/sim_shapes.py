"""ODE primitives fitted to the planners' solid pieces: a box or a cylinder per convex piece.

Debian's PyODE is built without trimesh support (``ode.GeomTriMesh`` raises "Trimesh support is
disabled") and has no convex geom, so each CoACD convex piece of
:func:`pr2_assembly.model.solids.solid_pieces` collides as the tighter of two primitives that
enclose it: its fitted box (:func:`pr2_assembly.model.solids.fitted_box`) or the smallest
cylinder about one of that box's axes. A round top is then a disc (its bounding box's corners,
21 % of the box, are free space in ODE as in the planners) and a pin a cylinder, while boxes and
L-shaped panels (box pieces) stay boxes. Units: m, kg; poses are 4x4 arrays in the mesh frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import ode
from trimesh.nsphere import minimum_nsphere

from pr2_assembly.model.solids import fitted_box, fitted_boxes, round_axis, solid_pieces

CYLINDER_GAIN = 0.9
"""A cylinder replaces the box only when it is this much smaller (round pieces, not prisms)."""


@dataclass(frozen=True)
class Primitive:
    """A box (``size`` = extents (3,)) or a cylinder (``size`` = (radius, length), axis local z);
    ``pose`` (4, 4) places its centre and axes in the mesh frame. ``fitted``: stands for a CoACD
    convex piece (which may stick out of the CAD surface), not an exact box of the mesh."""

    kind: str
    pose: np.ndarray
    size: tuple[float, ...]
    fitted: bool = True

    @property
    def volume(self) -> float:
        if self.kind == "box":
            return float(np.prod(self.size))
        radius, length = self.size
        return math.pi * radius**2 * length

    def inertia(self, mass: float) -> np.ndarray:
        """Inertia (3, 3) of the solid primitive about its centre, in the mesh frame's axes."""
        if self.kind == "box":
            x, y, z = np.asarray(self.size, float) ** 2
            local = mass / 12.0 * np.diag([y + z, x + z, x + y])
        else:
            r, h = self.size
            side = mass * (3.0 * r**2 + h**2) / 12.0
            local = np.diag([side, side, 0.5 * mass * r**2])
        rotation = self.pose[:3, :3]
        return rotation @ local @ rotation.T

    def geom(self, space):
        """An ODE geom of this shape (unplaced), marked ``fitted`` for :mod:`sim_contacts`."""
        if self.kind == "box":
            geom = ode.GeomBox(space, tuple(float(v) for v in self.size))
        else:
            geom = ode.GeomCylinder(space, float(self.size[0]), float(self.size[1]))
        geom.fitted = self.fitted
        return geom


def primitives_of(mesh) -> list[Primitive]:
    """The ODE primitives (mesh frame) of a mesh's solid pieces."""
    out = []
    for piece in solid_pieces(mesh):
        if piece.kind == "box":
            extents = tuple(np.asarray(piece.extents, float))
            out.append(Primitive("box", np.asarray(piece.pose, float), extents, fitted=False))
        else:
            best = fitted_primitive(piece.mesh)
            slabs = fitted_boxes(piece.mesh) if best.kind == "box" else []
            if len(slabs) > 1 and not _round(piece.mesh):  # a slanted leg: slabs keep its ends flat
                out += [Primitive("box", b.pose, tuple(np.asarray(b.extents, float))) for b in slabs]
            else:
                out.append(best)
    return out


def _round(hull) -> bool:
    return round_axis(hull) is not None


def fitted_primitive(hull) -> Primitive:
    """The smaller of the hull's fitted box and its tightest enclosing cylinder about a box axis."""
    box = fitted_box(hull)
    best = Primitive("box", np.asarray(box.pose, float), tuple(np.asarray(box.extents, float)))
    for axis in range(3):
        cylinder = _cylinder_about(np.asarray(hull.vertices, float), np.asarray(box.pose, float), axis)
        if cylinder.volume < CYLINDER_GAIN * best.volume:
            best = cylinder
    return best


def _cylinder_about(vertices: np.ndarray, frame: np.ndarray, axis: int) -> Primitive:
    """The smallest cylinder along ``frame``'s column ``axis`` enclosing ``vertices`` (N, 3)."""
    rotation = frame[:3, :3][:, [(axis + 1) % 3, (axis + 2) % 3, axis]]  # right-handed, z = axis
    local = vertices @ rotation
    centre_2d, radius = minimum_nsphere(local[:, :2])
    low, high = local[:, 2].min(), local[:, 2].max()
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = rotation @ np.array([centre_2d[0], centre_2d[1], (low + high) / 2.0])
    return Primitive("cylinder", pose, (float(radius), float(high - low)))
