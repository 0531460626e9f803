"""The moving part as FCL pieces queried against a fixed world: :class:`PartProbe`.

The world of a step is fixed while its part moves, so it goes into one FCL broad-phase manager;
the part is a few FCL objects whose transforms are set per query. A query stops at the first
contact. Padding grows (+, clearance margin) or shrinks (-, contact tolerance) the part's box
pieces, as in :mod:`pr2_assembly.model.collision`. Also the queries along motions built on a
probe (:func:`segment_free`, :func:`least_clearance`); :mod:`.part_probe` builds a step's probes.
Poses are 4x4 world arrays (m).
"""

from __future__ import annotations

import itertools
import math

import fcl
import numpy as np
import trimesh

from pr2_assembly.model import work_clock
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.geometry import interpolate, pose_error

_REQUEST = fcl.CollisionRequest()
SMALL_WORLD_PAIRS = 12  # up to this many (piece, world object) pairs are checked one by one


def _stop_at_first_contact(o1, o2, hit: list, collide=fcl.collide, result=fcl.CollisionResult) -> bool:
    # Called by FCL's broad phase for every AABB-overlapping pair: kept minimal (bound globals).
    if collide(o1, o2, _REQUEST, result()):
        hit[0] = True
    return hit[0]


def _place(obj, local, rotation: np.ndarray, translation: np.ndarray) -> None:
    """Pose one of a probe's pieces: ``local`` is its (rotation, centre) in the part, or None."""
    if local is None:
        obj.setRotation(rotation)
        obj.setTranslation(translation)
    else:
        obj.setTransform(fcl.Transform(rotation @ local[0], rotation @ local[1] + translation))


class PartProbe:
    """The moving part's pieces grown by ``padding`` (m), queried against a fixed FCL manager.

    ``measured``: with a negative padding (a contact tolerance), a hit is re-checked by measuring
    the penetration (:meth:`CollisionWorld.contact_depths`) against ``allowed(name)`` (m), for
    parts whose triangle pieces cannot shrink, that have listed ``overlaps`` or that are screwed
    to a partner by a thread (``threads(pose)``: the contacts the screw rule leaves out, per body).
    ``along`` (3,) of a query: the straight motion that brings the part there (a line's direction,
    a target's approach); the re-check then measures a face the motion slides along against one
    square to it exactly, as the task planner's sweeps do (:meth:`CollisionWorld.contact_depths`).
    """

    def __init__(self, pieces, padding: float, manager, measured=None):
        body = CollisionBody(pieces, padding=padding)
        self.measured = measured  # (world, allowed: name -> depth) or None
        # Pieces centred on the part frame (most boards and blocks) skip the composition.
        self.pieces = [
            (obj, None if np.allclose(p.pose, np.eye(4)) else (p.pose[:3, :3], p.pose[:3, 3]))
            for obj, p in zip(body.objects, pieces)
        ]
        # One broad-phase call per query: the single object, or the body's own manager.
        self.query = body.objects[0] if len(pieces) == 1 else body.manager
        self.body_manager = None if len(pieces) == 1 else body.manager
        self.hull = None if len(pieces) == 1 else _cached_hull(pieces, padding)
        self.manager = manager
        self.padding = padding
        self.source = pieces
        # A small world is checked pair by pair: the broad phase's Python callback per candidate
        # pair cost twice that on the MSL problems (4 to 8 boxes of walls and bars).
        world = manager.getObjects()
        small = len(world) * len(self.pieces) <= SMALL_WORLD_PAIRS
        self.direct = world if small else None
        self._measuring: CollisionBody | None = None  # the exact body of the re-check, built once

    def free_rt(self, rotation: np.ndarray, translation: np.ndarray, along=None) -> bool:
        """True when the part with rotation (3, 3) and translation (3,) touches nothing.

        A part of several pieces is first checked as the one box that encloses them all: one
        broad-phase pass where the pieces' overlapping AABBs would make several, and in the
        open (most samples) the answer.
        """
        if self.direct is not None:
            return self._free_direct(rotation, translation, along)
        if self.hull is not None:
            obj, (box_rotation, box_centre) = self.hull
            obj.setTransform(fcl.Transform(rotation @ box_rotation, rotation @ box_centre + translation))
            hit = [False]
            self.manager.collide(obj, hit, _stop_at_first_contact)
            if not hit[0]:
                return True
        for obj, local in self.pieces:
            _place(obj, local, rotation, translation)
        if self.body_manager is not None:
            self.body_manager.update()
        hit = [False]
        self.manager.collide(self.query, hit, _stop_at_first_contact)
        if hit[0] and self.measured is not None:
            return self._within_tolerance(rotation, translation, along)
        return not hit[0]

    def _free_direct(self, rotation: np.ndarray, translation: np.ndarray, along=None) -> bool:
        """:meth:`free_rt` by one narrow-phase query per (piece, world object) pair."""
        collide, result = fcl.collide, fcl.CollisionResult
        for obj, local in self.pieces:
            _place(obj, local, rotation, translation)
            for other in self.direct:
                if collide(obj, other, _REQUEST, result()):
                    if self.measured is not None:
                        return self._within_tolerance(rotation, translation, along)
                    return False
        return True

    def _within_tolerance(self, rotation: np.ndarray, translation: np.ndarray, along=None) -> bool:
        world, allowed, threads = self.measured
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rotation, translation
        if self._measuring is None:  # its triangle pieces' BVHs took 0.1 s a build (the lamp)
            self._measuring = CollisionBody(self.source, pose)
        else:
            self._measuring.set_pose(pose)
        depths = world.contact_depths(self._measuring, leave_out=threads(pose), along=along)
        return all(depth <= allowed(name) + 1e-9 for name, depth in depths.items())

    def free(self, pose: np.ndarray, along=None) -> bool:
        """True when the part at ``pose`` (4, 4), brought there along ``along`` (3,) if given,
        touches nothing."""
        return self.free_rt(pose[:3, :3], pose[:3, 3], along)


_HULLS: dict = {}  # (id(pieces), padding) -> (pieces, hull): the Scene's pieces live as long


def _cached_hull(pieces, padding: float) -> tuple:
    """:func:`_hull`, computed once for the same pieces and padding (an oriented box fit: ~6 ms)."""
    key = (id(pieces), round(padding, 12))
    kept = _HULLS.get(key)
    if kept is None or kept[0] is not pieces:
        if len(_HULLS) > 256:
            _HULLS.clear()
        kept = _HULLS[key] = (pieces, _hull(pieces, padding))
    geometry, pose = kept[1]
    return fcl.CollisionObject(geometry), pose


def _hull(pieces, padding: float) -> tuple:
    """FCL box geometry around the padded pieces, and its pose (rotation, translation) in the part frame."""
    points = []
    for piece in pieces:
        if piece.kind == "box":
            half = np.maximum(piece.extents + 2.0 * padding, 1e-5) / 2.0  # as collision._fcl_geometry
            corners = np.array(list(itertools.product(*((-h, h) for h in half))))
            points.append(corners @ piece.pose[:3, :3].T + piece.pose[:3, 3])
        else:
            points.append(np.asarray(piece.mesh.vertices))
    to_box, extents = trimesh.bounds.oriented_bounds(np.concatenate(points))
    pose = np.linalg.inv(to_box)
    return fcl.Box(*np.maximum(extents, 1e-5)), (pose[:3, :3], pose[:3, 3])


def motion(a: np.ndarray, b: np.ndarray):
    """Unit direction (3,) of the straight move a -> b (4, 4), or None when it turns or stays."""
    dpos, drot = pose_error(a, b)
    if drot > 1e-9 or dpos < 1e-12:
        return None
    return (b[:3, 3] - a[:3, 3]) / dpos


def segment_free(probe: PartProbe, a: np.ndarray, b: np.ndarray, radius: float, step: float) -> bool:
    """True when the poses on a -> b (excluding ``a``) are free, sampled so that no point of the
    part (within ``radius`` m of its origin) moves more than ``step`` m between two samples; a
    straight move is measured along its direction (:class:`PartProbe`)."""
    dpos, drot = pose_error(a, b)
    n = max(1, math.ceil((dpos + radius * drot) / step))
    along = motion(a, b)
    return all(probe.free(p, along=along) for p in interpolate(a, b, np.arange(1, n + 1) / n))


def least_clearance(probe: PartProbe, poses, deadline: float = math.inf) -> float:
    """Least distance (task units) of the probe's pieces to its world over ``poses`` (N, 4, 4).

    FCL's broad-phase distance, piece by piece; 0 where they touch. The poses are visited
    coarse to fine (every 16th, then the ones between...), so that where ``deadline`` (work
    clock: a distance query per piece counts) comes first, the poses measured are spread over
    the whole path (NaN when none was).
    """
    poses = np.asarray(poses)
    best, seen = math.inf, np.zeros(len(poses), dtype=bool)
    for stride in (16, 8, 4, 2, 1):
        for k in np.flatnonzero(~seen[::stride]) * stride:
            if work_clock.passed(deadline):
                return best if seen.any() else math.nan
            work_clock.tick(len(probe.pieces))
            seen[k] = True
            best = min(best, _distance(probe, poses[k]))
    return best


def _distance(probe: PartProbe, pose: np.ndarray) -> float:
    rotation, translation, best = pose[:3, :3], pose[:3, 3], math.inf
    for obj, local in probe.pieces:
        if local is None:
            obj.setTransform(fcl.Transform(rotation, translation))
        else:
            obj.setTransform(fcl.Transform(rotation @ local[0], rotation @ local[1] + translation))
        data = fcl.DistanceData()
        probe.manager.distance(obj, data, fcl.defaultDistanceCallback)
        best = min(best, max(float(data.result.min_distance), 0.0))
    return best
