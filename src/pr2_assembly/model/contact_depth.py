"""Penetration depth of FCL contacts, so touching and shallow overlap can be told from collision.

FCL's mesh-mesh (BVH-BVH) contacts carry no usable depth (it reports the triangles' size), while
mesh-primitive and primitive-primitive contacts carry GJK/EPA depths. A mesh-mesh contact names
the two intersecting triangles; their depth is the EPA depth of the two triangles as convex
polytopes, i.e. the shortest translation that separates them (exact for a face pushed into a
face, a lower bound for a deep overlap near an edge, which is the shallow case that matters here).

A pair of a triangle parallel to a motion and one square to it (:func:`deepest_pair`'s
``along``: the removal sweeps' direction) is measured exactly instead, by the separating axis
theorem: the shortest separating translation of two convex polytopes runs along a facet normal
of their Minkowski difference, for two triangles one of the two face normals or of the nine
cross products of an edge of each (:func:`pair_depths`). EPA fails on that flat pair: for a long
face sliding past a face square to the slide it reports how far the first reaches past the
second, i.e. the slide itself (the cabinet's door along its hinge rod past the body's end wall:
8 to 20 mm, growing 1 mm a mm of slide, where the two triangles separate by 2.56 mm), so a slide
read as a contact deepening. Elsewhere EPA is kept: its depths of a deep crossing of fine
triangles (a thread pulled straight out of its hole, a clip's wall driven into a rod) exceed the
exact pairs', which are a lower bound of the solids' depth that such a crossing hides (the width
of one triangle).
"""

from __future__ import annotations

import math

import fcl
import numpy as np

MAX_CONTACTS = 4000  # triangle pairs examined per query: enough for two panels lying face to face
PARALLEL_SIN = 1e-9  # |a x b| / (|a| |b|) below this: no axis (coplanar faces, parallel edges)
SLIDE_COS = 0.01  # |normal . motion| below this: a face the motion slides along; square: within 0.6 deg
_TRIANGLE_FACES = np.array([3, 0, 1, 2])


def _triangle_object(corners: np.ndarray) -> fcl.CollisionObject:
    return fcl.CollisionObject(fcl.Convex(np.asarray(corners, float), 1, _TRIANGLE_FACES), fcl.Transform())


def triangle_depth(tri_a: np.ndarray, tri_b: np.ndarray, enough: float = 0.0) -> float:
    """Depth (m) of two intersecting triangles ``(3, 3)`` (world frame), 0 when they only touch.

    The smallest of EPA's depth and the separations along the two face normals: EPA is unreliable
    for coplanar triangles (walls that coincide), where the normal separation is exactly 0. A
    normal separation of at most ``enough`` (m) is returned without running EPA (it is an upper
    bound of the depth, and the caller only asks whether the depth exceeds ``enough``).
    """
    bound = min(_normal_separation(tri_a, tri_b), _normal_separation(tri_b, tri_a))
    if bound <= enough:
        return bound
    return min(_epa_depth(tri_a, tri_b), bound)


def _epa_depth(tri_a: np.ndarray, tri_b: np.ndarray) -> float:
    result = fcl.CollisionResult()
    request = fcl.CollisionRequest(enable_contact=True)
    fcl.collide(_triangle_object(tri_a), _triangle_object(tri_b), request, result)
    return max((float(c.penetration_depth) for c in result.contacts), default=0.0)


def _normal_separation(tri_a: np.ndarray, tri_b: np.ndarray) -> float:
    """Shortest push along ``tri_a``'s normal that separates the two triangles (m)."""
    (ux, uy, uz), (vx, vy, vz) = tri_a[1] - tri_a[0], tri_a[2] - tri_a[0]
    normal = np.array([uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx])  # np.cross is slow
    length = math.sqrt(normal @ normal)
    if length < 1e-15:
        return math.inf
    a, b = tri_a @ (normal / length), tri_b @ (normal / length)
    return float(max(0.0, min(a.max() - b.min(), b.max() - a.min())))


def world_triangle(piece, body_pose: np.ndarray, index: int) -> np.ndarray:
    """Corner ``(3, 3)`` array of triangle ``index`` of a mesh piece, in the world frame."""
    return world_triangles(piece, body_pose, np.array([index]))[0]


def world_triangles(piece, body_pose: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Corners ``(N, 3, 3)`` of triangles ``indices`` (N,) of a mesh piece, in the world frame."""
    pose = body_pose @ piece.pose
    # vertices[faces] instead of mesh.triangles: that cached property re-hashes the mesh per access
    corners = np.asarray(piece.mesh.vertices)[np.asarray(piece.mesh.faces)[indices]]
    return corners @ pose[:3, :3].T + pose[:3, 3]


def crossing_points(tris_a: np.ndarray, tris_b: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """(N, 3) where each of the ``(N, 3, 3)`` triangle pairs crosses: the mean of the points at
    which an edge of one triangle passes through the other (the ends of their crossing segment);
    ``fallback`` (N, 3) for a pair with none (coplanar or only touching at an edge).

    FCL's mesh-mesh contact position is not on that segment: for a flank of a life-size leg's
    thread crossing a 17.5 mm tall triangle of its hole, it named the hole triangle's far vertex,
    outside the thread's cylinder, where the crossing lay 1.5 mm inside it.
    """
    points = np.concatenate([_edge_crossings(tris_a, tris_b), _edge_crossings(tris_b, tris_a)], axis=1)
    valid = np.isfinite(points[..., 0])
    count = valid.sum(axis=1)
    total = np.where(valid[..., None], points, 0.0).sum(axis=1)
    return np.where(count[:, None] > 0, total / np.maximum(count, 1)[:, None], fallback)


def _edge_crossings(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    """(N, 3, 3): where edge k of each ``tris_a`` passes through its ``tris_b`` (NaN where not)."""
    normal = np.cross(tris_b[:, 1] - tris_b[:, 0], tris_b[:, 2] - tris_b[:, 0])
    height = np.einsum("nkj,nj->nk", tris_a - tris_b[:, :1], normal)  # (N, 3) corners above b
    start, end = height, np.roll(height, -1, axis=1)
    crosses = (np.sign(start) != np.sign(end)) & (start != end)
    t = np.where(crosses, start / np.where(crosses, start - end, 1.0), np.nan)
    points = tris_a + t[..., None] * (np.roll(tris_a, -1, axis=1) - tris_a)
    inside = np.ones(t.shape, bool)
    for j in range(3):  # on the inner side of each of b's edges
        edge = tris_b[:, (j + 1) % 3] - tris_b[:, j]
        side = np.einsum("nkj,nj->nk", np.cross(edge[:, None], points - tris_b[:, j : j + 1]), normal)
        inside &= side >= -1e-12 * np.einsum("nj,nj->n", normal, normal)[:, None]
    return np.where((crosses & inside)[..., None], points, np.nan)


def separation_bounds(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    """:func:`_normal_separation` both ways, the smaller, for ``(N, 3, 3)`` triangle pairs (N,)."""
    return np.minimum(_normal_separations(tris_a, tris_b), _normal_separations(tris_b, tris_a))


def _normal_separations(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    normal = np.cross(tris_a[:, 1] - tris_a[:, 0], tris_a[:, 2] - tris_a[:, 0])
    length = np.linalg.norm(normal, axis=1)
    unit = normal / np.where(length < 1e-15, 1.0, length)[:, None]
    a = np.einsum("nkj,nj->nk", tris_a, unit)
    b = np.einsum("nkj,nj->nk", tris_b, unit)
    push = np.maximum(0.0, np.minimum(a.max(axis=1) - b.min(axis=1), b.max(axis=1) - a.min(axis=1)))
    return np.where(length < 1e-15, np.inf, push)


def deepest_pair(
    tris_a: np.ndarray, tris_b: np.ndarray, enough: float = 0.0, first: bool = False, along=None
) -> float:
    """The largest :func:`triangle_depth` of ``(N, 3, 3)`` triangle pairs (m).

    The normal bounds are computed at once; EPA runs only for the pairs whose bound exceeds
    ``enough``. With ``first``, the first pair measured deeper than ``enough`` ends the search
    (the caller only asks whether any is). ``along`` (3,): a motion; a pair of a triangle parallel
    to it and one square to it (within 0.6 deg, :data:`SLIDE_COS`) gets its exact depth
    (:func:`pair_depths`) instead.
    """
    bounds = separation_bounds(tris_a, tris_b)
    exact = _sliding(tris_a, tris_b, along) & (bounds > enough)
    if exact.any():
        bounds[exact] = pair_depths(tris_a[exact], tris_b[exact])
    deepest = float(bounds[(bounds <= enough) | exact].max(initial=0.0))
    for k in np.flatnonzero((bounds > enough) & ~exact):
        deepest = max(deepest, min(float(bounds[k]), _epa_depth(tris_a[k], tris_b[k])))
        if first and deepest > enough:
            break
    return deepest


def _sliding(tris_a: np.ndarray, tris_b: np.ndarray, along) -> np.ndarray:
    """(N,) bool: pairs in which one triangle is parallel to the motion ``along`` (3,) and the
    other square to it (none if ``along`` is None)."""
    if along is None:
        return np.zeros(len(tris_a), bool)
    along = np.asarray(along, float) / np.linalg.norm(along)
    cosines = []
    for tris in (tris_a, tris_b):
        normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        length = np.linalg.norm(normal, axis=1)
        cosines.append(np.where(length > 0, np.abs(normal @ along) / np.maximum(length, 1e-300), np.nan))
    parallel = [c < SLIDE_COS for c in cosines]
    square = [c > 1.0 - SLIDE_COS**2 / 2 for c in cosines]
    return (parallel[0] & square[1]) | (parallel[1] & square[0])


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


def pair_depths(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    """(N,) penetration depths (m) of ``(N, 3, 3)`` triangle pairs by the separating axis theorem:
    the least overlap of their projections on the 11 candidate axes, 0 for a separated pair or a
    degenerate one (no axis)."""
    least = _least_overlap(tris_a, tris_b)
    return np.where(np.isfinite(least), least, 0.0)


def _least_overlap(tris_a: np.ndarray, tris_b: np.ndarray) -> np.ndarray:
    """(N,) least overlap (m, >= 0) of the pairs' projections on the candidate axes; inf where no
    axis is defined."""
    axes, scale = _candidate_axes(np.roll(tris_a, -1, axis=1) - tris_a, np.roll(tris_b, -1, axis=1) - tris_b)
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
