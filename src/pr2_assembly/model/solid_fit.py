"""Primitives fitted to one convex piece, and the boxes that contain a primitive.

:func:`fitted_primitives` is the one rule that turns a CoACD convex piece into the box or
cylinder pieces every stage sees (:func:`pr2_assembly.model.solids.solid_shapes`): the tighter
of its fitted box and its smallest enclosing cylinder about one of that box's axes, or, for a
slanted piece, a stack of axis-aligned slabs. :func:`enclosing_boxes` is the one place a stage
that can only take boxes (a planner's grown probe) gets them: a cylinder becomes turned boxes
whose union contains it. Units: m; poses are 4x4 arrays in the mesh frame.
"""

from __future__ import annotations

import itertools

import numpy as np
import trimesh
from trimesh.nsphere import minimum_nsphere

from pr2_assembly.model.shapes import Piece

AABB_SLACK = 1.15  # an axis-aligned box this much larger than the oriented one is preferred
MAX_SLABS = 6  # a slanted piece (a splayed leg) becomes at most this many axis-aligned slabs
CYLINDER_GAIN = 0.9  # a cylinder replaces the box only when this much smaller (round, not prisms)
ROUND_BOXES = 4  # a cylinder is contained in this many boxes turned 180/N degrees apart
ROUND_MIN_CORNERS = 12  # a cross-section with fewer rim corners is a polygon, not a circle


def fitted_primitives(hull: trimesh.Trimesh) -> list[Piece]:
    """The box or cylinder pieces (mesh frame) standing for a convex piece, each holding ``hull``.

    The smaller of :func:`fitted_box` and the tightest enclosing cylinder (:func:`fitted_primitive`):
    a round top is a disc, a pin a cylinder. A slanted piece whose box would be tilted (a splayed
    leg, 7 degrees out) is a stack of axis-aligned slabs instead (:func:`_slabs`): a tilted box
    would stand on one edge of its end and tip the part over in ODE.
    """
    best = fitted_primitive(hull)
    if best.kind == "box" and round_axis(hull) is None:
        slabs = _slabs(hull)
        if len(slabs) > 1:
            return slabs
    return [best]


def fitted_box(hull: trimesh.Trimesh) -> Piece:
    """The box enclosing a convex piece: its mesh-frame AABB when nearly as tight as the
    oriented box (furniture is built along its axes, and a slightly tilted OBB of a clamped
    CoACD hull would stand on one edge), else the OBB."""
    obb = hull.bounding_box_oriented
    lo, hi = hull.bounds
    if np.prod(hi - lo) <= AABB_SLACK * obb.volume:
        return _box_between(lo, hi, hull)
    pose = np.asarray(obb.primitive.transform, float)
    return Piece("box", pose, np.asarray(obb.primitive.extents, float), hull)


def fitted_primitive(hull: trimesh.Trimesh) -> Piece:
    """The smaller of the hull's fitted box and its tightest enclosing cylinder about a box axis."""
    best = box = fitted_box(hull)
    for axis in range(3):
        cylinder = _cylinder_about(hull, box.pose, axis)
        if cylinder.volume < CYLINDER_GAIN * best.volume:
            best = cylinder
    return best


def _cylinder_about(hull: trimesh.Trimesh, frame: np.ndarray, axis: int) -> Piece:
    """The smallest cylinder along ``frame``'s column ``axis`` enclosing the hull's vertices."""
    vertices = np.asarray(hull.vertices, float)
    rotation = frame[:3, :3][:, [(axis + 1) % 3, (axis + 2) % 3, axis]]  # right-handed, z = axis
    local = vertices @ rotation
    centre_2d, radius = minimum_nsphere(local[:, :2])
    low, high = local[:, 2].min(), local[:, 2].max()
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = rotation @ np.array([centre_2d[0], centre_2d[1], (low + high) / 2.0])
    return Piece("cylinder", pose, np.array([2.0 * radius, 2.0 * radius, high - low], float), hull)


def round_axis(hull: trimesh.Trimesh) -> int | None:
    """The mesh axis a piece is round about (its rim a circle: >= :data:`ROUND_MIN_CORNERS`
    corners at the largest radius, no gap over 45 degrees between them), else None."""
    lo, hi = hull.bounds
    centre = (lo + hi) / 2.0
    for axis in range(3):
        plane = [i for i in range(3) if i != axis]
        radial = np.asarray(hull.vertices)[:, plane] - centre[plane]
        radius = np.linalg.norm(radial, axis=1)
        rim = radial[radius > 0.98 * radius.max()]
        angles = np.unique(np.round(np.arctan2(rim[:, 1], rim[:, 0]), 4))
        if len(angles) < ROUND_MIN_CORNERS:
            continue
        gaps = np.diff(np.append(angles, angles[0] + 2.0 * np.pi))
        extents = (hi - lo)[plane]
        if gaps.max() <= np.pi / 4 and abs(extents[0] - extents[1]) <= 0.02 * extents.max():
            return axis
    return None


def _slabs(hull: trimesh.Trimesh) -> list[Piece]:
    """The fewest slabs (up to :data:`MAX_SLABS`) cut across the longest mesh-frame axis whose
    boxes together are within :data:`AABB_SLACK` of the oriented box's volume; else the single
    fitted box. Slabs keep the flat ends where the mesh has them."""
    lo, hi = hull.bounds
    if np.prod(hi - lo) <= AABB_SLACK * hull.bounding_box_oriented.volume:
        return [fitted_box(hull)]
    axis = int(np.argmax(hi - lo))
    for count in range(2, MAX_SLABS + 1):
        cuts = np.linspace(lo[axis], hi[axis], count + 1)
        slabs = [_slab_bounds(hull, axis, a, b) for a, b in itertools.pairwise(cuts)]
        volume = sum(float(np.prod(top - bottom)) for bottom, top in slabs)
        if volume <= AABB_SLACK * hull.bounding_box_oriented.volume:
            return [_box_between(bottom, top, hull) for bottom, top in slabs]
    return [fitted_box(hull)]


def _slab_bounds(hull: trimesh.Trimesh, axis: int, low: float, high: float):
    """(lower, upper) corners (3,) of the part of a convex hull between two planes across ``axis``."""
    vertices = np.asarray(hull.vertices)
    inside = vertices[(vertices[:, axis] >= low) & (vertices[:, axis] <= high)]
    normal = np.eye(3)[axis]
    sections = [trimesh.intersections.mesh_plane(hull, normal, normal * h) for h in (low, high)]
    points = np.vstack([inside, *(np.reshape(s, (-1, 3)) for s in sections)])
    return points.min(axis=0), points.max(axis=0)


def _box_between(lower: np.ndarray, upper: np.ndarray, hull: trimesh.Trimesh | None) -> Piece:
    centre = np.eye(4)
    centre[:3, 3] = (lower + upper) / 2.0
    return Piece("box", centre, np.asarray(upper - lower, float), hull)


def enclosing_boxes(piece: Piece) -> list[Piece]:
    """Box pieces whose union contains ``piece`` (a box or cylinder), for box-only consumers.

    A box is itself. A cylinder is :data:`ROUND_BOXES` boxes turned about its axis by 180/N
    degrees each, every one 2 r long and 2 r tan(90/N degrees) wide: their union is a 4N-pointed
    star whose radius is between 1 and 1/cos(90/N degrees) (1.08) times the cylinder's, with the
    same bounds along the cylinder's frame. One square box would reach 1.41 r at its corners,
    closing gaps a round foot passes.
    """
    if piece.kind == "box":
        return [piece]
    if piece.kind != "cylinder":
        raise ValueError(f"enclosing_boxes takes a box or cylinder piece, not {piece.kind!r}")
    radius, length = piece.extents[0] / 2.0, piece.extents[2]
    half_angle = np.pi / (2 * ROUND_BOXES)
    extents = np.array([2.0 * radius, 2.0 * radius * np.tan(half_angle), length])
    boxes = []
    for k in range(ROUND_BOXES):
        turn = trimesh.transformations.rotation_matrix(2.0 * half_angle * k, [0.0, 0.0, 1.0])
        boxes.append(Piece("box", piece.pose @ turn, extents.copy(), piece.mesh))
    return boxes


def piece_surface(piece: Piece, padding: float = 0.0) -> trimesh.Trimesh:
    """The triangles of ``piece`` (mesh frame), grown by ``padding``: a box or a cylinder (64
    sides) as its primitive, a convex or mesh piece as its own triangles (not grown)."""
    if piece.kind == "box":
        extents = np.maximum(np.asarray(piece.extents) + 2.0 * padding, 1e-5)
        return trimesh.creation.box(extents, transform=piece.pose)
    if piece.kind == "cylinder":
        radius = max(piece.extents[0] / 2.0 + padding, 1e-5)
        length = max(piece.extents[2] + 2.0 * padding, 1e-5)
        return trimesh.creation.cylinder(radius, length, sections=64, transform=piece.pose)
    return piece.mesh.copy().apply_transform(piece.pose)
