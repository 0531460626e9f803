"""Decompose a part or obstacle mesh into primitive pieces shared by FCL and ODE.

Furniture parts are mostly boards and blocks: a mesh whose connected components are boxes
becomes exact boxes (fast, robust contacts in both FCL and ODE); a closed convex component is
kept as a convex piece; anything else (open CAD surfaces, concave or hollow parts, a component
nested inside another one, i.e. the inner wall of a shell) keeps its exact triangles, so a
hollow frame stays hollow. Degenerate triangles (two equal corners) are dropped first.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import trimesh

from pr2_assembly.model.errors import AssemblyError, ErrorCode

BOX_VOLUME_TOLERANCE = 1e-3  # relative: a component is a box when it fills its OBB this well
MIN_SOLID_EXTENT_M = 1e-6  # thinner than this a closed component is a sheet, not a solid
MAX_SOLID_COMPONENTS = 256  # closed components of one mesh; the shipped worlds have up to 44


@dataclass(frozen=True, eq=False)
class Piece:
    """One primitive piece of a mesh, in the mesh's frame.

    kind: ``"box"`` (``extents`` (3,) full side lengths, ``pose`` 4x4 centre frame),
    ``"cylinder"`` (``extents`` = (2 r, 2 r, length), its axis ``pose``'s local z),
    ``"convex"`` or ``"mesh"`` (``mesh`` holds the triangles, ``pose`` is identity).
    A box or cylinder fitted to a convex piece (:mod:`pr2_assembly.model.solid_fit`) keeps that
    convex hull in ``mesh``: it is ``fitted`` (it may stick out of the CAD surface a little).
    """

    kind: str
    pose: np.ndarray
    extents: np.ndarray | None = None
    mesh: trimesh.Trimesh | None = None

    @property
    def fitted(self) -> bool:
        """True for a primitive fitted to a convex piece, False for an exact box of the mesh."""
        return self.kind in ("box", "cylinder") and self.mesh is not None

    @property
    def volume(self) -> float:
        """Volume (m^3) of the solid piece."""
        if self.kind == "box":
            return float(np.prod(self.extents))
        if self.kind == "cylinder":
            return float(np.pi / 4.0 * self.extents[0] ** 2 * self.extents[2])
        return abs(float(self.mesh.volume))


def _is_solid(component: trimesh.Trimesh) -> bool:
    """Closed, outward-facing and not flat: only such a component may stand for a solid."""
    if not component.is_watertight or len(component.vertices) < 4:
        return False
    return bool(np.min(component.extents) > MIN_SOLID_EXTENT_M and component.volume > 0.0)


def _box_piece(component: trimesh.Trimesh) -> Piece | None:
    obb = component.bounding_box_oriented
    if abs(component.volume - obb.volume) <= (BOX_VOLUME_TOLERANCE * obb.volume):
        return Piece("box", np.asarray(obb.primitive.transform), np.asarray(obb.primitive.extents))
    return None


def _enclosing(components: list[trimesh.Trimesh], chunk: int = 256) -> np.ndarray:
    """(N,) True where another component lies inside the component's bounds: it is then a
    wall, not a solid. Vectorized in row chunks: a CAD export whose normals split it into
    18,000 components was 3e8 Python calls (hours) one pair at a time."""
    bounds = np.array([c.bounds for c in components], dtype=float).reshape(-1, 2, 3)
    lower, upper = bounds[:, 0], bounds[:, 1]
    found = np.zeros(len(components), dtype=bool)
    for start in range(0, len(components), chunk):
        lo = lower[start : start + chunk, None] + MIN_SOLID_EXTENT_M  # a component never holds itself
        hi = upper[start : start + chunk, None] - MIN_SOLID_EXTENT_M
        inside = np.all(lower[None] > lo, axis=2) & np.all(upper[None] < hi, axis=2)
        found[start : start + chunk] = inside.any(axis=1)
    return found


def clean(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """A copy without degenerate (zero-area) triangles and unreferenced vertices."""
    mesh = mesh.copy()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    return mesh


_CACHE_SIZE = 256
_decomposed: OrderedDict = OrderedDict()  # content key -> pieces; a task's meshes repeat per call
_decomposed_lock = threading.Lock()


def decompose(mesh: trimesh.Trimesh) -> list[Piece]:
    """Split ``mesh`` into boxes / convex hulls / raw triangle pieces (mesh frame).

    Results are memoized by the mesh's content (trimesh's hash of vertices and faces), since
    every planning call of a task decomposes the same meshes (~10 ms each).
    """
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces))
    with _decomposed_lock:  # service handlers of a node run in threads
        if key in _decomposed:
            _decomposed.move_to_end(key)
            return list(_decomposed[key])
    pieces = tuple(_decompose(mesh))
    with _decomposed_lock:
        _decomposed[key] = pieces
        if len(_decomposed) > _CACHE_SIZE:
            _decomposed.popitem(last=False)
    return list(pieces)


def _decompose(mesh: trimesh.Trimesh) -> list[Piece]:
    mesh = clean(mesh)
    # repair=False: trimesh would otherwise fill the holes of an open component (a missing face)
    components = mesh.split(only_watertight=False, repair=False) if len(mesh.faces) else []
    pieces = []
    nested = _enclosing(components) if components else []
    solids = [_is_solid(c) and not nested[i] for i, c in enumerate(components)]
    if sum(solids) > MAX_SOLID_COMPONENTS:  # each is fitted on its own (~10 ms): a bound on the work
        problem = f"{sum(solids):,} closed components, more than the limit of {MAX_SOLID_COMPONENTS:,}"
        raise AssemblyError(problem, ErrorCode.INVALID_MESH)
    for component, solid in zip(components, solids):
        box = _box_piece(component) if solid else None
        if box is not None:
            pieces.append(box)
        elif solid and component.is_convex:
            pieces.append(Piece("convex", np.eye(4), mesh=component))
        else:
            pieces.append(Piece("mesh", np.eye(4), mesh=component))
    return pieces


def box_mesh(extents, center=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """An axis-aligned box mesh with full side lengths ``extents`` centred at ``center``."""
    box = trimesh.creation.box(extents=np.asarray(extents, dtype=float))
    box.apply_translation(np.asarray(center, dtype=float))
    return box


def boxes_mesh(boxes) -> trimesh.Trimesh:
    """Concatenate disjoint boxes ``[(extents, center), ...]`` into one mesh (pieces stay boxes)."""
    return trimesh.util.concatenate([box_mesh(e, c) for e, c in boxes])
