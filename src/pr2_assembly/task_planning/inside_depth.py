"""How deep a moving part's vertices lie inside a closed body: the depth a deep crossing hides.

The removal sweeps' exact check (:meth:`.disassembly.AssemblyModel._surface_check`) measures
the depth of each pair of crossing triangles, a lower bound of the solids' depth that is one
triangle wide for a deep crossing: the chair's seat lifted 5 mm with its bolts in the back's
holes measured under its 1 mm allowance, while its bolts' vertices lay 3.9 mm inside the back's
posts. Where the body is closed (watertight), the signed distance of the part's vertices into
it is that depth (measured behind the nearest samples' face planes). Units m; poses 4x4 world arrays.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

SPACING_M = 0.0007
"""Surface samples of the body this far apart (the depth's resolution): 0.1 to 0.5 s a body."""
MAX_SAMPLES = 200_000
MAX_VERTICES = 4000
"""Vertices of a part inside the body's bounds asked at most (beyond it, an even stride over all
of them, the same at every pose):
a cabinet door has 20,000 inside its body's bounds; the chair seat's bolts lifted into the
back, 474."""
REACH_M = 0.01
"""Vertices farther than this from the surface are not looked at (a far query walks much of the
tree: the lamp's took 0.1 s): a sweep meets a crossing millimetre by millimetre, long before."""
NEIGHBOURS = 6
"""A vertex is inside when it lies behind the faces of all of its nearest samples: beside a
convex edge one face's sample says behind, the other's in front (a lone nearest sample put the
seat's vertices beside the back's hole rims 3.3 mm inside it)."""


class InsideDepth:
    """The deepest of a part's vertices inside one closed body at its pose.

    The body's surface is sampled every :data:`SPACING_M` (seeded) into a KD-tree: a vertex is
    inside when it lies behind the faces of its :data:`NEIGHBOURS` nearest samples, as deep as
    the least of its distances behind their face planes (thousands of vertices in milliseconds;
    trimesh's exact signed distance took 2.5 s a query on the chair's back)."""

    def __init__(self, mesh: trimesh.Trimesh, pose: np.ndarray):
        count = int(min(MAX_SAMPLES, max(1000, mesh.area / SPACING_M**2)))
        points, faces = trimesh.sample.sample_surface(mesh, count, seed=0)
        self.points = points @ pose[:3, :3].T + pose[:3, 3]
        self.normals = np.asarray(mesh.face_normals)[faces] @ pose[:3, :3].T
        self.tree = cKDTree(self.points)
        self.lower, self.upper = self.points.min(axis=0), self.points.max(axis=0)

    def depth(self, vertices: np.ndarray, leave_out=None) -> float:
        """Deepest (m) of ``vertices`` (n, 3 world) inside the body, 0 when none is; ``leave_out``
        (``points -> (n,) bool``) drops vertices first (a thread's)."""
        index = np.flatnonzero(np.all((vertices >= self.lower) & (vertices <= self.upper), axis=1))
        if len(index) > MAX_VERTICES:  # a stride over the whole array: the same ones at every pose
            index = index[index % -(-len(vertices) // MAX_VERTICES) == 0]
        near = vertices[index]
        if leave_out is not None and len(near):
            near = near[~np.asarray(leave_out(near), bool)]
        if not len(near):
            return 0.0
        near = near[self._behind(near, 1)[0]]  # most are in front of their nearest sample: cheap
        if not len(near):
            return 0.0
        behind, depth = self._behind(near, NEIGHBOURS)
        return float(np.max(depth[behind])) if np.any(behind) else 0.0

    def _behind(self, points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """((n,) bool: behind the faces of all ``k`` nearest samples, (n,) depth behind them: the
        least distance behind those samples' face planes, exact on a flat face whatever the
        samples' spacing)."""
        distance, index = self.tree.query(points, k=k, distance_upper_bound=REACH_M)
        if k == 1:
            distance, index = distance[:, None], index[:, None]
        found = np.all(np.isfinite(distance), axis=1)  # within reach of k samples
        index = np.where(np.isfinite(distance), index, 0)
        offsets = points[:, None, :] - self.points[index]
        along = np.einsum("ijk,ijk->ij", offsets, self.normals[index])  # < 0: behind the face
        return found & np.all(along < 0.0, axis=1), np.min(-along, axis=1)
