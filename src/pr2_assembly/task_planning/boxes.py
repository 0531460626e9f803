"""Piece boxes: the world AABBs of a body's primitive pieces (ROS-free; metres).

Every body is a set of primitive pieces (:mod:`pr2_assembly.model.shapes`); here each piece is also
kept as its world AABB. For a box whose axes are world axes (every part and obstacle of the
shipped worlds, at every pose they use) the AABB *is* the piece, so overlap tests on AABBs are
exact; other pieces (rotated boxes, convex hulls, raw triangles) use the AABB only as a broad
phase and FCL for the narrow phase (:mod:`.sweeps`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.geometry import transform_points

_ALIGN_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class Boxes:
    """World AABBs of the pieces of one or more bodies.

    lo, hi : (k, 3) arrays, corners (m). aligned : (k,) bool, True where the piece is a box
    whose axes are world axes. owner : (k,) str array, body names. items : k x (Piece, (4, 4)
    body pose) for the FCL narrow phase.
    """

    lo: np.ndarray
    hi: np.ndarray
    aligned: np.ndarray
    owner: np.ndarray
    items: tuple

    @staticmethod
    def concat(groups) -> Boxes:
        """One :class:`Boxes` from several (order kept)."""
        groups = list(groups)
        if not groups:
            empty = np.zeros((0, 3))
            return Boxes(empty, empty, np.zeros(0, bool), np.zeros(0, object), ())
        return Boxes(
            np.concatenate([g.lo for g in groups]),
            np.concatenate([g.hi for g in groups]),
            np.concatenate([g.aligned for g in groups]),
            np.concatenate([g.owner for g in groups]),
            tuple(item for g in groups for item in g.items),
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """AABB (lo (3,), hi (3,)) of all pieces."""
        return self.lo.min(axis=0), self.hi.max(axis=0)


def body_boxes(name: str, pieces, pose: np.ndarray) -> Boxes:
    """Boxes of a body made of ``pieces`` (body frame) at world ``pose`` (4x4)."""
    lo, hi, aligned = [], [], []
    for piece in pieces:
        world = pose @ piece.pose
        if piece.kind == "box":
            rot = np.abs(world[:3, :3])
            half = rot @ (np.asarray(piece.extents) / 2.0)
            lo.append(world[:3, 3] - half)
            hi.append(world[:3, 3] + half)
            aligned.append(bool(np.all((rot < _ALIGN_TOL) | (rot > 1.0 - _ALIGN_TOL))))
        else:
            vertices = transform_points(world, np.asarray(piece.mesh.vertices))
            lo.append(vertices.min(axis=0))
            hi.append(vertices.max(axis=0))
            aligned.append(False)
    items = tuple((piece, pose) for piece in pieces)
    return Boxes(np.array(lo), np.array(hi), np.array(aligned), np.array([name] * len(pieces), object), items)
