"""Penetration depth of FCL contacts, so touching and shallow overlap can be told from collision.

FCL's mesh-mesh (BVH-BVH) contacts carry no usable depth (it reports the triangles' size), while
mesh-primitive and primitive-primitive contacts carry GJK/EPA depths. A mesh-mesh contact names
the two intersecting triangles; their depth is the EPA depth of the two triangles as convex
polytopes, i.e. the shortest translation that separates them (exact for a face pushed into a
face, a lower bound for a deep overlap near an edge, which is the shallow case that matters here).
"""

from __future__ import annotations

import math

import fcl
import numpy as np

MAX_CONTACTS = 4000  # triangle pairs examined per query: enough for two panels lying face to face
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


def deepest_pair(tris_a: np.ndarray, tris_b: np.ndarray, enough: float = 0.0, first: bool = False) -> float:
    """The largest :func:`triangle_depth` of ``(N, 3, 3)`` triangle pairs (m).

    The normal bounds are computed at once; EPA runs only for the pairs whose bound exceeds
    ``enough``. With ``first``, the first pair measured deeper than ``enough`` ends the search
    (the caller only asks whether any is).
    """
    bounds = separation_bounds(tris_a, tris_b)
    deepest = float(bounds[bounds <= enough].max(initial=0.0))
    for k in np.flatnonzero(bounds > enough):
        deepest = max(deepest, min(float(bounds[k]), _epa_depth(tris_a[k], tris_b[k])))
        if first and deepest > enough:
            break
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
