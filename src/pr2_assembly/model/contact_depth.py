"""Penetration depth of FCL contacts, so touching and shallow overlap can be told from collision.

FCL's mesh-mesh (BVH-BVH) contacts carry no usable depth (it reports the triangles' size), while
mesh-primitive and primitive-primitive contacts carry GJK/EPA depths. A mesh-mesh contact names
the two intersecting triangles; their depth is the penetration depth of the two triangles as
convex polytopes, i.e. the shortest translation that separates them (exact for a face pushed into
a face, a lower bound for a deep overlap near an edge, which is the shallow case that matters here).

It is computed exactly by the separating axis theorem: the shortest separating translation of
two convex polytopes runs along a facet normal of their Minkowski difference, and for two
triangles those are the two face normals and the nine cross products of an edge of each, so the
depth is the least overlap of the two along these 11 axes. FCL's EPA, used before, is unreliable
on flat polytopes: for a long face sliding past the end face of another it reported how far the
first reached past the second (the cabinet's door sliding along its body: 8 to 20 mm growing with
the slide, where the two triangles separate by 2.6 mm), so a slide read as a contact deepening.
"""

from __future__ import annotations

import numpy as np

MAX_CONTACTS = 4000  # triangle pairs examined per query: enough for two panels lying face to face
PARALLEL_SIN = 1e-9  # |a x b| / (|a| |b|) below this: no axis (coplanar faces, parallel edges)


def triangle_depth(tri_a: np.ndarray, tri_b: np.ndarray, enough: float = 0.0) -> float:
    """Depth (m) of two intersecting triangles ``(3, 3)`` (world frame), 0 when they only touch
    (coplanar walls that coincide: the overlap along their common normal is 0). ``enough`` is
    unused (kept for callers that only ask whether the depth exceeds it)."""
    return float(pair_depths(np.asarray(tri_a, float)[None], np.asarray(tri_b, float)[None])[0])


def pair_depths(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    """(N,) penetration depths (m) of ``(N, 3, 3)`` triangle pairs by the separating axis theorem:
    the least overlap of their projections on the 11 candidate axes, 0 for a separated pair or a
    degenerate one (no axis)."""
    least = _least_overlap(tris_a, tris_b)
    return np.where(np.isfinite(least), least, 0.0)


def _least_overlap(tris_a: np.ndarray, tris_b: np.ndarray, faces_only: bool = False) -> np.ndarray:
    """(N,) least overlap (m, >= 0) of the pairs' projections on the candidate axes (only the two
    face normals with ``faces_only``: an upper bound of the depth); inf where no axis is defined."""
    axes, scale = _candidate_axes(np.roll(tris_a, -1, axis=1) - tris_a, np.roll(tris_b, -1, axis=1) - tris_b)
    if faces_only:
        axes, scale = axes[:, :2], scale[:, :2]
    length = np.linalg.norm(axes, axis=2)
    valid = length > PARALLEL_SIN * scale
    unit = axes / np.where(valid, length, 1.0)[..., None]
    on_a = np.einsum("nkj,naj->nak", tris_a, unit)  # (N, axes, 3): corners projected on each axis
    on_b = np.einsum("nkj,naj->nak", tris_b, unit)
    overlap = np.minimum(on_a.max(axis=2) - on_b.min(axis=2), on_b.max(axis=2) - on_a.min(axis=2))
    return np.maximum(np.where(valid, overlap, np.inf).min(axis=1), 0.0)


def _candidate_axes(edges_a: np.ndarray, edges_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 11, 3) axes (the two face normals, then edge x edge) from ``(N, 3, 3)`` edge vectors,
    and (N, 11) the products of the two lengths each is crossed from."""
    pairs = [(edges_a[:, 0], edges_a[:, 1]), (edges_b[:, 0], edges_b[:, 1])]
    pairs += [(edges_a[:, i], edges_b[:, j]) for i in range(3) for j in range(3)]
    first = np.stack([u for u, _ in pairs], axis=1)
    second = np.stack([v for _, v in pairs], axis=1)
    return np.cross(first, second), np.linalg.norm(first, axis=2) * np.linalg.norm(second, axis=2)


def world_triangle(piece, body_pose: np.ndarray, index: int) -> np.ndarray:
    """Corner ``(3, 3)`` array of triangle ``index`` of a mesh piece, in the world frame."""
    return world_triangles(piece, body_pose, np.array([index]))[0]


def world_triangles(piece, body_pose: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Corners ``(N, 3, 3)`` of triangles ``indices`` (N,) of a mesh piece, in the world frame."""
    pose = body_pose @ piece.pose
    # vertices[faces] instead of mesh.triangles: that cached property re-hashes the mesh per access
    corners = np.asarray(piece.mesh.vertices)[np.asarray(piece.mesh.faces)[indices]]
    return corners @ pose[:3, :3].T + pose[:3, 3]


def deepest_pair(tris_a: np.ndarray, tris_b: np.ndarray, enough: float = 0.0, first: bool = False) -> float:
    """The largest :func:`triangle_depth` of ``(N, 3, 3)`` triangle pairs (m), in numpy batches.

    The overlaps along the face normals (an upper bound of each depth) come first; the full axis
    test runs only for the pairs whose bound exceeds ``enough`` (the others count as their bound:
    the caller only asks whether the depth exceeds ``enough``). ``first`` is unused.
    """
    tris_a, tris_b = np.asarray(tris_a, float), np.asarray(tris_b, float)
    bounds = _least_overlap(tris_a, tris_b, faces_only=True)
    deep = bounds > enough
    deepest = float(bounds[~deep].max(initial=0.0))
    if deep.any():
        deepest = max(deepest, float(pair_depths(tris_a[deep], tris_b[deep]).max()))
    return deepest


def contact_depth(contact, side_1, side_2, enough: float = 0.0) -> float:
    """Depth (m) of one FCL contact; ``side_k = (piece, body_pose)`` of ``contact.o{k}``
    (``enough``: see :func:`triangle_depth`)."""
    piece_1, pose_1 = side_1
    piece_2, pose_2 = side_2
    if piece_1.kind in ("box", "cylinder") or piece_2.kind in ("box", "cylinder"):  # GJK/EPA depth
        return max(float(contact.penetration_depth), 0.0)
    tri_1 = world_triangle(piece_1, pose_1, contact.b1)
    tri_2 = world_triangle(piece_2, pose_2, contact.b2)
    return triangle_depth(tri_1, tri_2, enough)


def contacts_depth(contacts, side_1, side_2) -> float:
    """The deepest :func:`contact_depth` (m) of FCL ``contacts`` between the same two sides, the
    triangle pairs measured in one batch."""
    (piece_1, pose_1), (piece_2, pose_2) = side_1, side_2
    if not contacts:
        return 0.0
    if piece_1.kind in ("box", "cylinder") or piece_2.kind in ("box", "cylinder"):
        return max(max(float(c.penetration_depth), 0.0) for c in contacts)
    tris_1 = world_triangles(piece_1, pose_1, np.array([c.b1 for c in contacts]))
    tris_2 = world_triangles(piece_2, pose_2, np.array([c.b2 for c in contacts]))
    return deepest_pair(tris_1, tris_2)
