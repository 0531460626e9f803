"""Squeezes of a round part: a column or a bulb pressed at two opposite points of its surface.

:func:`pr2_assembly.arm_planning.squeeze.squeeze_proposals` presses two opposite flat faces
of the convex hull, which a round part does not have: the hull of a 17 cm column is strips a
few millimetres wide, of a bulb small triangles, and none holds the 3 x 2 cm fingertip front.
A person squeezes such a part all the same: each hand presses where the surface faces it, and
the squeeze holds when both contacts push along one line through the centre of mass (no lever
for the weight about it) and along the surface normal there (no wedge pushing the part out).

So, for a part without a flat-face squeeze (:func:`curved_squeezes`): the squeeze axes are the
directions of the faces of the simulator's solid's hull (below) that have an opposite face
(within 3 deg), the largest first, at least
:data:`AXIS_SEPARATION_DEG` apart, spread farthest-first so the first few cover every side. Along
each, the line through the centre of mass leaves the exact mesh at two points; a pad presses
there when the exact surface normal is within 3 deg of the axis and the point is the solid's
outermost along the axis (the hull's support, within 1 mm: nothing rises past the pad). The
simulator's solid of the part (:func:`~pr2_assembly.model.solids.solid_shapes`, fitted boxes
and cylinders) must face the pad there too, within 1 mm of the exact surface: a column's
fitted boxes have corners where the exact column is round, and a pad pressed on a corner
slides off it (the life-size round-table leg dropped from a squeeze at 45 deg to its boxes).
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from trimesh.ray.ray_triangle import ray_triangle_id

from pr2_assembly.model.geometry import across_axes
from pr2_assembly.model.solid_fit import piece_surface
from pr2_assembly.model.solids import solid_centre_of_mass, solid_shapes

AXIS_SEPARATION_DEG = 20.0  # squeeze axes of a round part at least this far apart
MAX_AXES = 12  # a sphere would give ~50; the farthest-first order puts every side in the first few


def curved_squeezes(mesh: trimesh.Trimesh, squeeze_of, limits: dict) -> list:
    """The squeezes (``squeeze_of(index, faces, roll, offset, width)`` each, the flat-face
    maker) of round surfaces of ``mesh`` (part frame). ``limits``: ``parallel_cos``,
    ``on_surface_m``, ``min_width``, ``max_width``, ``rolls``, ``step`` and ``max_offset``, those
    of the flat-face squeezes: where the line through the centre of mass meets no pressable
    point (a bulb's neck, a column's taper), the nearest parallel line on the ``step`` grid in
    each of four directions across the axis, as for flat faces."""
    hull = mesh.convex_hull
    if float(np.max(hull.extents)) <= limits["min_width"]:  # the jaws fit round it everywhere
        return []
    com = solid_centre_of_mass(mesh)
    surfaces = (mesh, _solid_surface(mesh))
    found = []  # axes along the simulator's solid's faces: where it presses flat, largest first
    for axis in _spread(_antipodal_axes(surfaces[1].convex_hull, limits["parallel_cos"])):
        across = hull.vertices @ axis
        if float(across.max() - across.min()) <= limits["min_width"]:  # no ray cast: too narrow
            continue
        for offset, ends in _lines(surfaces, hull, com, axis, limits):
            width = float(np.linalg.norm(ends[0] - ends[1]))
            if not limits["min_width"] < width <= limits["max_width"]:
                continue
            faces = ((axis, ends[0] - offset, None), (-axis, ends[1] - offset, None))
            for roll in limits["rolls"]:
                found.append(squeeze_of(len(found), faces, roll, offset, width))
    return found


def _lines(surfaces, hull, com: np.ndarray, axis: np.ndarray, limits: dict) -> list:
    """``[(offset (3,), (point a, point b))]``: the line through the centre of mass if both its
    ends press, else the nearest pressing line in each direction ``+-u, +-v`` across the axis."""
    nearest_z, beside = across_axes(axis)
    u, v = beside, -nearest_z  # in this order the directions are tried (and squeezes listed)
    steps = np.arange(1, round(limits["max_offset"] / limits["step"]) + 1) * limits["step"]
    offsets = [np.zeros(3)] + [t * w for w in (u, -u, v, -v) for t in steps]
    ends = [_pressing(surfaces, hull, com + np.array(offsets), sign * axis, limits) for sign in (1.0, -1.0)]
    pressing = [(o, (a, b)) for o, a, b in zip(offsets, *ends) if a is not None and b is not None]
    if pressing and not np.any(pressing[0][0]):
        return pressing[:1]
    kept, lines = set(), []
    for offset, pair in pressing:  # offsets in order of distance within each direction
        direction = int(np.argmax([offset @ w for w in (u, -u, v, -v)]))
        if direction not in kept:
            kept.add(direction)
            lines.append((np.round(offset, 9), pair))
    return lines


def _antipodal_axes(hull: trimesh.Trimesh, parallel_cos: float) -> list[np.ndarray]:
    """Unit hull face normals that have an opposite hull face normal within ``parallel_cos``,
    largest face first (rounded areas, then face index: the same order on any machine), one of
    each pair, at least :data:`AXIS_SEPARATION_DEG` from every axis kept before."""
    normals = np.asarray(hull.face_normals, dtype=float)
    order = sorted(range(len(normals)), key=lambda k: (-round(float(hull.area_faces[k]), 9), k))
    separate = math.cos(math.radians(AXIS_SEPARATION_DEG))
    kept: list[np.ndarray] = []
    for k in order:
        n = normals[k]
        if any(abs(float(n @ other)) >= separate for other in kept):
            continue
        if float(np.max(normals @ -n)) >= parallel_cos:
            kept.append(n)
    return kept


def _spread(axes: list[np.ndarray]) -> list[np.ndarray]:
    """``axes`` farthest-first (each next the one at the largest angle from those before, by
    ``|cos|``), at most :data:`MAX_AXES`: the first few squeezes tried press from every side."""
    if not axes:
        return []
    left, ordered = list(axes[1:]), [axes[0]]
    while left and len(ordered) < MAX_AXES:
        nearest = [max(abs(float(a @ b)) for b in ordered) for a in left]
        ordered.append(left.pop(int(np.argmin(np.round(nearest, 9)))))
    return ordered


def _solid_surface(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The surfaces of the simulator's solid pieces of ``mesh`` (overlapping, one mesh)."""
    return trimesh.util.concatenate([piece_surface(piece) for piece in solid_shapes(mesh)])


def _pressing(surfaces, hull, origins: np.ndarray, direction: np.ndarray, limits: dict) -> list:
    """Per origin: the exact surface's pad point (:func:`_contacts`) where the simulator's solid
    also faces ``direction`` within ``on_surface_m`` of it along the line; else None."""
    exact, solid = surfaces
    points = _contacts(exact, hull, origins, direction, limits)
    solid_points = _contacts(solid, None, origins, direction, limits)
    return [
        p if p is not None and q is not None and abs((q - p) @ direction) <= limits["on_surface_m"] else None
        for p, q in zip(points, solid_points)
    ]


def _contacts(mesh, hull, origins: np.ndarray, direction: np.ndarray, limits: dict) -> list:
    """Per origin (N, 3): where the line from it along ``direction`` leaves ``mesh``, if the
    surface there faces ``direction`` (within ``parallel_cos``) and (``hull`` not None) is the
    solid's outermost along it (the hull's support, within ``on_surface_m``: nothing rises
    past the pad); else None. The last exit is found on distances rounded to 1e-9 m: where
    the ray leaves through an edge, it faces ``direction`` if one of the edge's triangles does."""
    rays = np.repeat(direction[None], len(origins), axis=0)
    # trimesh's own float64 ray test (mesh.ray would switch to embree, float32, where it is
    # installed), every hit: RayMeshIntersector.intersects_location keeps one triangle of an edge
    every_hit = ray_triangle_id(mesh.triangles, origins, rays, mesh.face_normals, mesh.triangles_tree)
    triangles, ray_of, points = every_hit
    found: list = [None] * len(origins)
    if len(triangles) == 0:  # no line meets the mesh (trimesh then gives points of shape (0,))
        return found
    along = np.round(np.einsum("ij,j->i", points - origins[ray_of], direction), 9)
    facing = mesh.face_normals[triangles] @ direction >= limits["parallel_cos"]
    outermost = np.inf if hull is None else float(np.max(hull.vertices @ direction))
    for k in np.unique(ray_of):
        hits = np.flatnonzero(ray_of == k)
        last = hits[along[hits] == along[hits].max()]  # the last exit is the outer surface
        if not np.any(facing[last]):
            continue
        point = points[last[np.argmax(facing[last])]]
        if hull is None or outermost - float(point @ direction) <= limits["on_surface_m"]:
            found[int(k)] = point
    return found
