"""The search's collision check of a free-flying body: its triangles against the world's, one FCL call.

MSL checks a problem with PQP on triangle soups: the body's triangles against ``Obst``'s. This
probe does the same with FCL: the body's pieces (boxes grown by the margin, or its own
triangles) as one BVH, the world (obstacles, and the parts the body collides with, at their
poses) as another; a query is one ``fcl.collide`` call, half the cost of the broad phase of
:class:`part_probe.PartProbe` (which calls back into Python per candidate pair) on the MSL
problems. Like PQP it sees triangles that cross, not a body wholly inside another: the final
re-check (:func:`object_lines.path_free`) looks at the path with the solid pieces.
"""

from __future__ import annotations

import fcl
import numpy as np
import trimesh

from pr2_assembly.model.solid_fit import piece_surface

_REQUEST = fcl.CollisionRequest()


def pieces_mesh(pieces, padding: float = 0.0, pose: np.ndarray | None = None) -> trimesh.Trimesh | None:
    """The triangles of ``pieces`` (boxes grown by ``padding``), moved by ``pose`` (4, 4); None if none."""
    meshes = [piece_surface(piece, padding) for piece in pieces]
    if not meshes:
        return None
    mesh = trimesh.util.concatenate(meshes)
    return mesh if pose is None else mesh.apply_transform(pose)


def bvh_object(mesh: trimesh.Trimesh) -> fcl.CollisionObject:
    """An FCL BVH object of ``mesh``'s triangles (identity transform)."""
    model = fcl.BVHModel()
    model.beginModel(len(mesh.vertices), len(mesh.faces))
    model.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


class TriangleProbe:
    """``free_rt`` / ``free`` of a body (its ``pieces``, grown by ``padding``) against ``world``.

    ``world`` is a :class:`pr2_assembly.model.collision.CollisionWorld`; poses are 4x4 (task units).
    """

    def __init__(self, pieces, padding: float, world):
        self.padding = padding
        self.pieces_source = pieces
        self.body = bvh_object(pieces_mesh(pieces, padding))
        parts = [pieces_mesh(world.body(n).pieces, 0.0, world.body(n).pose) for n in world.names]
        parts = [m for m in parts if m is not None]
        self.world = bvh_object(trimesh.util.concatenate(parts)) if parts else None

    def free_rt(self, rotation: np.ndarray, translation: np.ndarray) -> bool:
        """True when the body with rotation (3, 3) and translation (3,) crosses no world triangle."""
        if self.world is None:
            return True
        self.body.setTransform(fcl.Transform(rotation, translation))
        return not fcl.collide(self.body, self.world, _REQUEST, fcl.CollisionResult())

    def free(self, pose: np.ndarray) -> bool:
        """:meth:`free_rt` of a 4x4 pose."""
        return self.free_rt(pose[:3, :3], pose[:3, 3])
