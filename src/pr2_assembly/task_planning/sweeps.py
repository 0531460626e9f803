"""Straight sweeps of piece boxes and the contact model's depth test (ROS-free; metres).

A sweep translates a moving body's pieces along a direction and names the static bodies it hits:
aligned box pairs are decided exactly from their AABBs (:mod:`.boxes`), every other pair that the
AABBs cannot rule out goes to FCL, which measures whether the move deepens the contact beyond
what the task allows (docs/furniture_bench.md, "One contact model").
"""

from __future__ import annotations

import math

import fcl
import numpy as np

from pr2_assembly.model.contact_depth import MAX_CONTACTS, contact_depth
from pr2_assembly.task_planning.boxes import Boxes
from pr2_assembly.task_planning.thread_sweep import ScrewedBody

CONTACT_TOLERANCE_M = 5e-4  # moving boxes shrink by this: resting contact (0.1 mm seams) never blocks
FCL_STEP_M = 4e-3  # narrow-phase step; <= half the thinnest piece of the worlds (8 mm ledges)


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
    threads=None,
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
    threads : dict, optional
        ``{owner: ThreadSweep}``: partners screwed to the moving body, swept along their thread's
        axis; their contacts inside the thread are left out (:mod:`.thread_sweep`), and their
        aligned boxes go to FCL, which can leave them out.
    """
    direction = np.asarray(direction, dtype=float)
    keep = ~np.isin(static.owner, list(ignore)) if len(ignore) else np.ones(len(static.owner), bool)
    a_lo, a_hi = _shrunk(moving, CONTACT_TOLERANCE_M)
    enter, leave = _intervals(a_lo, a_hi, static.lo, static.hi, direction)
    active = (enter < distance) & (leave > 0.0) & (enter < leave) & keep[None, :]
    threads = threads or {}
    exact = moving.aligned[:, None] & static.aligned[None, :] & exact_boxes
    if threads:
        exact &= ~np.isin(static.owner, list(threads))[None, :]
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
            screw = ScrewedBody(threads[owner], moving.items[i], items) if owner in threads else None
            allowance = allowed.get(owner, CONTACT_TOLERANCE_M)
            if deepens(moving.items[i], items, direction, span, allowance, confirm, screw):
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


def deepens(item, body, direction, span, allowance: float, confirm=None, screw=None) -> bool:
    """True when moving piece ``item`` = (piece, pose) along ``direction`` over ``span`` = (t0, t1)
    (m) takes its contact with ``body`` (the (piece, pose) items of one static body) deeper than it
    is at the start by more than ``allowance`` (m).

    The contact model of docs/furniture_bench.md: a touch or a listed overlap does not block a
    motion that separates the two or slides along their contact, only one that deepens it. The
    depth is the body's (its deepest piece), so that a solid split into convex pieces is judged
    as one solid. ``confirm(t)``, when given, must also hold at that travel (see
    :func:`sweep_hits`'s ``surfaces``). ``screw`` (a :class:`.thread_sweep.ScrewedBody`) leaves
    out the thread's pieces at each travel: the screw rule.
    """
    start = travel_depth(item, body, direction, 0.0, screw)
    t0, t1 = span
    n = max(1, math.ceil((t1 - t0) / FCL_STEP_M))
    for t in t0 + (np.arange(n) + 0.5) * (t1 - t0) / n:
        if travel_depth(item, body, direction, t, screw) > start + allowance and (
            confirm is None or confirm(float(t))
        ):
            return True
    return False


def travel_depth(item, body, direction, travel: float, screw=None) -> float:
    """Depth (m) of moving piece ``item`` = (piece, pose), moved ``travel`` along ``direction``,
    into ``body`` (its deepest piece; without the thread's pieces under ``screw``)."""
    piece, pose = item
    shifted = pose.copy()
    shifted[:3, 3] += travel * np.asarray(direction, float)
    others = body if screw is None else screw.items_at(travel)
    return max((piece_depth(piece, shifted, other, other_pose) for other, other_pose in others), default=0.0)
