"""Piece boxes, straight sweeps, resting contacts and gravity support (ROS-free; metres).

Every body is a set of primitive pieces (:mod:`pr2_assembly.model.shapes`); here each piece is also
kept as its world AABB. For a box whose axes are world axes (every part and obstacle of the
shipped worlds, at every pose they use) the AABB *is* the piece, so overlap tests on AABBs are
exact; other pieces (rotated boxes, convex hulls, raw triangles) use the AABB only as a broad
phase and FCL for the narrow phase.

Support rule (deterministic):

(a) *resting*: the pieces of present bodies whose tops lie within ``CONTACT_GAP_M`` below a piece
    bottom of the part and overlap it in xy give contact rectangles; the part is supported when
    its centre of mass projects into the convex hull of their corners (``HULL_MARGIN_M``);
(b) *held*: it touches something below and is laterally confined - a ``CONFINE_M`` shift is
    blocked both ways along x and along y (a hole), or both ways along one axis (a slot) while
    the centre of mass lies inside the contacts' span along the other axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
import trimesh

from pr2_assembly.model.contact_depth import MAX_CONTACTS, contact_depth
from pr2_assembly.model.geometry import transform_points

CONTACT_TOLERANCE_M = 5e-4  # moving boxes shrink by this: resting contact (0.1 mm seams) never blocks
CONTACT_GAP_M = 2e-3  # a top face this far below a bottom face carries it
CONFINE_M = 3e-3  # lateral shift that a hole or slot wall must block
HULL_MARGIN_M = 1e-3
FCL_STEP_M = 4e-3  # narrow-phase step; <= half the thinnest piece of the worlds (8 mm ledges)
ABOVE_GAP_M = 5e-3  # "directly above" (paper's inner test): a top this far under the lowest corner
BESIDE_GAP_M = 5e-3  # "between parts": flanking pieces this far away
_ALIGN_TOL = 1e-6
_TOL = 5e-4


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


def _shrunk(boxes: Boxes, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """AABBs of the box pieces shrunk by ``tol`` (never below a quarter of their size)."""
    is_box = np.array([piece.kind == "box" for piece, _ in boxes.items], bool)
    amount = np.minimum(tol, (boxes.hi - boxes.lo) / 4.0) * is_box[:, None]
    return boxes.lo + amount, boxes.hi - amount


def _intervals(a_lo, a_hi, b_lo, b_hi, direction) -> tuple[np.ndarray, np.ndarray]:
    """Open intervals (m, n) of t where box a + t * direction strictly overlaps box b."""
    enter = np.full((len(a_lo), len(b_lo)), -np.inf)
    leave = np.full_like(enter, np.inf)
    for axis in range(3):
        low = b_lo[None, :, axis] - a_hi[:, None, axis]
        high = b_hi[None, :, axis] - a_lo[:, None, axis]
        step = direction[axis]
        if abs(step) < 1e-12:
            enter = np.where((low >= 0.0) | (high <= 0.0), np.inf, enter)
            continue
        t1, t2 = low / step, high / step
        enter = np.maximum(enter, np.minimum(t1, t2))
        leave = np.minimum(leave, np.maximum(t1, t2))
    return enter, leave


def sweep_hits(
    moving: Boxes,
    direction,
    distance: float,
    static: Boxes,
    ignore=(),
    *,
    exact_boxes=True,
    allowed=None,
    surfaces=None,
) -> set:
    """Owners of ``static`` that ``moving`` touches while translating along ``direction``.

    Parameters
    ----------
    moving, static : Boxes
        The moving body (its box pieces shrink by ``CONTACT_TOLERANCE_M``) and what it may hit.
    direction : (3,) unit vector; distance : float
        The motion is ``t * direction`` for ``0 <= t <= distance`` (m); 0 tests the start pose.
    ignore : owners of ``static`` to skip.
    exact_boxes : bool
        Decide aligned box pairs from their AABBs (exact); False sends every pair to FCL.
    allowed : dict, optional
        ``{owner: depth (m)}`` a contact with that owner may deepen by before it blocks (the
        task's contact tolerance or listed overlap); default ``CONTACT_TOLERANCE_M``.
    surfaces : callable, optional
        ``surfaces(owner, t) -> bool``: do the exact surfaces of the moving body, moved by
        ``t * direction``, penetrate ``owner`` deeper than allowed (the loader's measure)? A
        solid piece that deepens blocks only where they do: convex pieces fill grooves and
        thread roots, so their depth alone is not the part's.
    """
    direction = np.asarray(direction, dtype=float)
    keep = ~np.isin(static.owner, list(ignore)) if len(ignore) else np.ones(len(static.owner), bool)
    a_lo, a_hi = _shrunk(moving, CONTACT_TOLERANCE_M)
    enter, leave = _intervals(a_lo, a_hi, static.lo, static.hi, direction)
    active = (enter < distance) & (leave > 0.0) & (enter < leave) & keep[None, :]
    exact = moving.aligned[:, None] & static.aligned[None, :] & exact_boxes
    hits = set(static.owner[np.nonzero((active & exact).any(axis=0))[0]])
    allowed = allowed or {}
    groups: dict = {}  # (moving piece, owner) -> ([static pieces], start, end of the span)
    for i, j in zip(*np.nonzero(active & ~exact)):
        items, t0, t1 = groups.get((i, static.owner[j]), ([], np.inf, 0.0))
        groups[(i, static.owner[j])] = ([*items, static.items[j]], min(t0, enter[i, j]), max(t1, leave[i, j]))
    for (i, owner), (items, t0, t1) in groups.items():
        if owner not in hits:
            span = (max(t0, 0.0), min(t1, distance))
            confirm = (lambda t, owner=owner: surfaces(owner, t)) if surfaces else None
            if deepens(
                moving.items[i], items, direction, span, allowed.get(owner, CONTACT_TOLERANCE_M), confirm
            ):
                hits.add(owner)
    return hits


def piece_depth(piece_a, pose_a: np.ndarray, piece_b, pose_b: np.ndarray) -> float:
    """Penetration depth (m) of two pieces at body poses ``pose_a``, ``pose_b``; 0 when apart.

    Solid pieces (boxes, convex hulls) get GJK/EPA's depth of the solids; a raw triangle piece is
    measured on its triangles exactly as the task loader measures contact
    (:func:`pr2_assembly.model.contact_depth.contact_depth`).
    """
    objects = [fcl.CollisionObject(_solid_geometry(p), fcl.Transform()) for p in (piece_a, piece_b)]
    for obj, piece, pose in zip(objects, (piece_a, piece_b), (pose_a, pose_b)):
        world = pose @ piece.pose
        obj.setTransform(fcl.Transform(world[:3, :3], world[:3, 3]))
    solid = piece_a.kind != "mesh" and piece_b.kind != "mesh"
    request = fcl.CollisionRequest(num_max_contacts=1 if solid else MAX_CONTACTS, enable_contact=True)
    result = fcl.CollisionResult()
    if not fcl.collide(objects[0], objects[1], request, result):
        return 0.0
    if solid:
        return max((max(float(c.penetration_depth), 0.0) for c in result.contacts), default=0.0)
    sides = ((piece_a, pose_a), (piece_b, pose_b))  # FCL reports o1 of the first object
    return max(contact_depth(c, *sides) for c in result.contacts)


_SOLIDS: dict = {}  # id(piece) -> (piece, FCL geometry): convex hulls built once
MAX_SOLIDS = 4096  # pieces kept: a long-lived node forgets the oldest tasks' (the piece is held)


def _solid_geometry(piece):
    if piece.kind == "box":
        return fcl.Box(*piece.extents)
    if id(piece) not in _SOLIDS:
        mesh = piece.mesh
        if piece.kind == "convex":
            faces = np.column_stack([np.full(len(mesh.faces), 3), mesh.faces]).ravel()
            geometry = fcl.Convex(np.asarray(mesh.vertices, float), len(mesh.faces), faces)
        else:
            geometry = fcl.BVHModel()
            geometry.beginModel(len(mesh.vertices), len(mesh.faces))
            geometry.addSubModel(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int32))
            geometry.endModel()
        if len(_SOLIDS) >= MAX_SOLIDS:
            del _SOLIDS[next(iter(_SOLIDS))]  # oldest first (dicts keep insertion order)
        _SOLIDS[id(piece)] = (piece, geometry)
    return _SOLIDS[id(piece)][1]


def deepens(item, body, direction, span, allowance: float, confirm=None) -> bool:
    """True when moving piece ``item`` = (piece, pose) along ``direction`` over ``span`` = (t0, t1)
    (m) takes its contact with ``body`` (the (piece, pose) items of one static body) deeper than it
    is at the start by more than ``allowance`` (m).

    The contact model of docs/furniture_bench.md: a touch or a listed overlap does not block a
    motion that separates the two or slides along their contact, only one that deepens it. The
    depth is the body's (its deepest piece), so that a solid split into convex pieces is judged
    as one solid. ``confirm(t)``, when given, must also hold at that travel (see
    :func:`sweep_hits`'s ``surfaces``).
    """
    piece, pose = item

    def depth(at: np.ndarray) -> float:
        return max(piece_depth(piece, at, other, other_pose) for other, other_pose in body)

    start = depth(pose)
    t0, t1 = span
    n = max(1, math.ceil((t1 - t0) / FCL_STEP_M))
    for t in t0 + (np.arange(n) + 0.5) * (t1 - t0) / n:
        shifted = pose.copy()
        shifted[:3, 3] += t * direction
        if depth(shifted) > start + allowance and (confirm is None or confirm(float(t))):
            return True
    return False


def contact_rects(upper: Boxes, lower: Boxes) -> tuple[np.ndarray, np.ndarray]:
    """Where ``lower`` carries ``upper``: owners (r,) of ``lower`` and xy rectangles (r, 4).

    A rectangle ``[x0, y0, x1, y1]`` is the xy overlap of a piece bottom of ``upper`` with a piece
    top of ``lower`` lying 0..``CONTACT_GAP_M`` below it (or ``CONTACT_TOLERANCE_M`` above).
    """
    ok, (x0, y0, x1, y1) = _contacts(upper, lower)
    i, j = np.nonzero(ok)
    return lower.owner[j], np.stack([x0[i, j], y0[i, j], x1[i, j], y1[i, j]], axis=1).reshape(-1, 4)


def resting_on(upper: Boxes, lower: Boxes) -> set:
    """Owners of ``upper`` that ``lower`` carries (see :func:`contact_rects`)."""
    ok, _ = _contacts(upper, lower)
    return set(upper.owner[np.nonzero(ok.any(axis=1))[0]])


def _contacts(upper: Boxes, lower: Boxes):
    gap = upper.lo[:, None, 2] - lower.hi[None, :, 2]
    x0 = np.maximum(upper.lo[:, None, 0], lower.lo[None, :, 0])
    x1 = np.minimum(upper.hi[:, None, 0], lower.hi[None, :, 0])
    y0 = np.maximum(upper.lo[:, None, 1], lower.lo[None, :, 1])
    y1 = np.minimum(upper.hi[:, None, 1], lower.hi[None, :, 1])
    ok = (gap >= -CONTACT_TOLERANCE_M) & (gap <= CONTACT_GAP_M) & (x1 - x0 > 1e-6) & (y1 - y0 > 1e-6)
    ok &= upper.owner[:, None] != lower.owner[None, :]
    return ok, (x0, y0, x1, y1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (h, 2) of xy ``points`` (k, 2) (monotone chain)."""
    pts = sorted({(round(float(x), 9), round(float(y), 9)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts).reshape(-1, 2)

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def inside_hull(point, hull: np.ndarray, margin: float = HULL_MARGIN_M) -> bool:
    """True when xy ``point`` lies in the convex polygon ``hull`` (h, 2), grown by ``margin`` (m)."""
    if len(hull) < 3:
        return False
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        edge = b - a
        if _cross(a, b, point) < -margin * float(np.linalg.norm(edge)):
            return False
    return True


@dataclass(frozen=True, eq=False)
class SupportInfo:
    """What could carry one part at one pose: contacts and the bodies that confine it.

    com : (2,) xy of the centre of mass (m). owners : (r,) str, rects : (r, 4) contacts as in
    :func:`contact_rects`. confiners : ``{"+x": set, "-x": set, "+y": set, "-y": set}`` of
    bodies blocking a ``CONFINE_M`` shift.
    """

    com: np.ndarray
    owners: np.ndarray
    rects: np.ndarray
    confiners: dict

    @property
    def neighbours(self) -> set:
        """Every body this part's support could depend on."""
        return set(self.owners).union(*self.confiners.values())


def support_info(part: Boxes, com_xy, others: Boxes) -> SupportInfo:
    """Contacts and confiners of ``part`` among ``others`` (which may include the part itself)."""
    name = part.owner[0]
    owners, rects = contact_rects(part, others)
    confiners = {}
    for sign, label in ((1.0, "+"), (-1.0, "-")):
        for axis, axis_name in enumerate("xy"):
            direction = np.zeros(3)
            direction[axis] = sign
            confiners[label + axis_name] = sweep_hits(part, direction, CONFINE_M, others, ignore=[name])
    return SupportInfo(np.asarray(com_xy, float), owners, rects, confiners)


def unsupported_reason(info: SupportInfo, present) -> str:
    """'' when the part is supported by the bodies in ``present``, else why not."""
    keep = np.array([owner in present for owner in info.owners], bool)
    if not keep.any():
        return "nothing under it"
    rects = info.rects[keep]
    corners = np.concatenate([rects[:, [0, 1]], rects[:, [2, 1]], rects[:, [2, 3]], rects[:, [0, 3]]])
    if inside_hull(info.com, convex_hull(corners)):
        return ""
    held = {
        a: bool(info.confiners["+" + a] & present) and bool(info.confiners["-" + a] & present) for a in "xy"
    }
    in_x = rects[:, 0].min() - HULL_MARGIN_M <= info.com[0] <= rects[:, 2].max() + HULL_MARGIN_M
    in_y = rects[:, 1].min() - HULL_MARGIN_M <= info.com[1] <= rects[:, 3].max() + HULL_MARGIN_M
    if (held["x"] and held["y"]) or (held["y"] and in_x) or (held["x"] and in_y):
        return ""
    carriers = ", ".join(sorted(set(info.owners[keep])))
    return f"centre of mass outside its support on {carriers}"


# ----------------------------------------------------------------------------- the paper's inner test


def lowest_corner(part) -> np.ndarray:
    """(3,) lowest vertex of ``part`` at its goal (m); ties: smallest x, then smallest y."""
    vertices = np.round(transform_points(part.goal, np.asarray(part.mesh.vertices)), 9)
    low = vertices[vertices[:, 2] <= vertices[:, 2].min() + 1e-6]
    return low[np.lexsort((low[:, 1], low[:, 0]))[0]]


def directly_above(corner: np.ndarray, boxes: Boxes, name: str) -> bool:
    """True when a piece of another body has its top within ``ABOVE_GAP_M`` under ``corner``."""
    inside = np.all((boxes.lo[:, :2] - _TOL <= corner[:2]) & (corner[:2] <= boxes.hi[:, :2] + _TOL), axis=1)
    close = (boxes.hi[:, 2] >= corner[2] - ABOVE_GAP_M) & (boxes.hi[:, 2] <= corner[2] + _TOL)
    return bool(np.any(inside & close & (boxes.owner != name)))


def between_parts(part: Boxes, others: Boxes) -> bool:
    """True when pieces of ``others`` flank ``part`` within ``BESIDE_GAP_M`` both ways along x or y."""
    lo, hi = part.bounds()
    for axis, cross in ((0, 1), (1, 0)):
        facing = np.ones(len(others.lo), bool)
        for k in (cross, 2):
            facing &= (others.lo[:, k] < hi[k] - _TOL) & (others.hi[:, k] > lo[k] + _TOL)
        below = (
            facing & (others.hi[:, axis] <= lo[axis] + _TOL) & (others.hi[:, axis] >= lo[axis] - BESIDE_GAP_M)
        )
        above = (
            facing & (others.lo[:, axis] >= hi[axis] - _TOL) & (others.lo[:, axis] <= hi[axis] + BESIDE_GAP_M)
        )
        if below.any() and above.any():
            return True
    return False


# ----------------------------------------------------------------------------- parking orientation


def resting_rotation(part, pose: np.ndarray) -> np.ndarray:
    """(3, 3) rotation for parking: ``pose``'s if the part rests stably on its lowest face there,
    else the one putting the largest convex-hull facet that carries the centre of mass down."""
    rot = pose[:3, :3]
    if _rests_stably(part.mesh, rot):
        return rot
    hull = part.mesh.convex_hull
    for k in np.argsort(-np.round(hull.facets_area, 9), kind="stable"):
        turned = trimesh.geometry.align_vectors(hull.facets_normal[k], [0.0, 0.0, -1.0])[:3, :3]
        if _rests_stably(part.mesh, turned):
            return turned
    return rot


def _rests_stably(mesh, rot: np.ndarray) -> bool:
    vertices = np.asarray(mesh.vertices) @ rot.T
    low = vertices[vertices[:, 2] <= vertices[:, 2].min() + 1e-3, :2]
    return inside_hull((rot @ np.asarray(mesh.center_mass))[:2], convex_hull(low), margin=0.0)
