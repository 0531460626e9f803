"""FCL collision world: part and obstacle meshes as primitive pieces, queried with padding.

A body is the set of FCL objects of one mesh's pieces (:mod:`pr2_assembly.model.shapes`): exact
boxes, and exact triangle BVH models for every other piece. Queries take a ``padding`` (m) on the
*query* body: positive = clearance margin (boxes grow), negative = contact tolerance (resting
contact, e.g. a board lying on legs, is not a collision). Boxes shrink by the tolerance; a
triangle piece cannot shrink, so its contacts are measured (:mod:`.contact_depth`) and those no
deeper than the tolerance are dropped.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterable

import fcl
import numpy as np
import trimesh

from pr2_assembly.model import work_clock
from pr2_assembly.model.contact_depth import MAX_CONTACTS, crossing_points, deepest_pair, world_triangles
from pr2_assembly.model.interrupts import c_callback_call
from pr2_assembly.model.shapes import Piece, decompose

PRIMITIVES = ("box", "cylinder")  # pieces FCL holds as primitives: padded, depths from GJK/EPA


def _fcl_geometry(piece: Piece, padding: float):
    if piece.kind == "box":
        extents = np.maximum(piece.extents + 2.0 * padding, 1e-5)
        return fcl.Box(*extents)
    if piece.kind == "cylinder":  # a solid_shapes piece: radius and both ends padded
        radius, length = piece.extents[0] / 2.0 + padding, piece.extents[2] + 2.0 * padding
        return fcl.Cylinder(max(radius, 1e-5), max(length, 1e-5))
    work_clock.tick_geometry(len(piece.mesh.faces) // work_clock.BVH_FACES_PER_UNIT + 1)
    model = fcl.BVHModel()
    model.beginModel(len(piece.mesh.vertices), len(piece.mesh.faces))
    model.addSubModel(np.asarray(piece.mesh.vertices), np.asarray(piece.mesh.faces))
    model.endModel()
    return model


def _fcl_transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])


SHARED_GEOMETRY_CACHE = 128
"""Meshes whose FCL geometries :func:`posed_objects` keeps (a BVH of a 40k-triangle part is a
few MB; a task has a handful of distinct meshes)."""
# (mesh content key, padding) -> (pieces, geometries)
_shared_lock = threading.Lock()
_shared: OrderedDict = work_clock.memo("collision.shared", OrderedDict, lock=_shared_lock)


def shared_geometries(mesh: trimesh.Trimesh, padding: float = 0.0) -> tuple[tuple, tuple]:
    """``(pieces, FCL geometries)`` of ``mesh`` (:func:`decompose`), built once per mesh content
    and padding: a triangle piece's BVH took 15 ms to build, for every candidate pose of a layout
    search. The geometries are shared by every caller: only for queries that do not map contacts
    back to bodies by geometry (a :class:`CollisionWorld` gives each body its own)."""
    key = (hash(mesh), len(mesh.vertices), len(mesh.faces), round(float(padding), 9))
    with _shared_lock:
        if key in _shared:
            _shared.move_to_end(key)
            return _shared[key]
    pieces = tuple(decompose(mesh))
    entry = (pieces, tuple(_fcl_geometry(p, padding) for p in pieces))
    with _shared_lock:
        _shared[key] = entry
        while len(_shared) > SHARED_GEOMETRY_CACHE:
            _shared.popitem(last=False)
    return entry


def posed_objects(mesh: trimesh.Trimesh, pose: np.ndarray, padding: float = 0.0) -> list:
    """FCL objects of ``mesh``'s pieces at world ``pose`` (4, 4), on :func:`shared_geometries`:
    the objects of a :class:`CollisionBody` at that pose, without building its BVHs again."""
    pose = np.asarray(pose, dtype=float)
    pieces, geometries = shared_geometries(mesh, padding)
    return [fcl.CollisionObject(g, _fcl_transform(pose @ p.pose)) for p, g in zip(pieces, geometries)]


class CollisionBody:
    """The FCL objects of one mesh (pieces), movable as one rigid body.

    Parameters
    ----------
    mesh : trimesh.Trimesh or list of Piece
        Geometry in the body frame (metres).
    pose : (4, 4) array
        Body pose in the world.
    padding : float
        Grow (+) or shrink (-) the box and cylinder pieces by this many metres on every side.
    shared : bool
        Take the geometries of :func:`shared_geometries` (``mesh`` must be a Trimesh). A world
        maps contacts back to bodies by geometry, so a query body and a world body must not
        both share one mesh's geometries.
    """

    def __init__(self, mesh, pose: np.ndarray | None = None, padding: float = 0.0, shared: bool = False):
        if shared:
            pieces, geometries = shared_geometries(mesh, padding)
            self.pieces, self.geometries = list(pieces), list(geometries)
        else:
            self.pieces = decompose(mesh) if isinstance(mesh, trimesh.Trimesh) else list(mesh)
            self.geometries = [_fcl_geometry(p, padding) for p in self.pieces]
        self.padding = padding
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g in self.geometries]
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()
        self.pose = np.eye(4)
        self.set_pose(np.eye(4) if pose is None else pose)

    def set_pose(self, pose: np.ndarray) -> None:
        """Move the body to ``pose`` (4x4, world frame)."""
        self.pose = np.asarray(pose, dtype=float)
        for piece, obj in zip(self.pieces, self.objects):
            obj.setTransform(_fcl_transform(self.pose @ piece.pose))
        self.manager.update()


class CollisionWorld:
    """Named static bodies (obstacles and parts at rest) that query bodies are checked against."""

    def __init__(self):
        self._bodies: dict[str, CollisionBody] = {}
        self._owner: dict[int, str] = {}
        self._side: dict[int, tuple] = {}  # id(geometry) -> (body, piece index)
        self._manager: fcl.DynamicAABBTreeCollisionManager | None = None

    @property
    def names(self) -> list[str]:
        """Names of the bodies in the world."""
        return list(self._bodies)

    def body(self, name: str) -> CollisionBody:
        """The body called ``name``."""
        return self._bodies[name]

    def add(
        self, name: str, mesh, pose: np.ndarray, padding: float = 0.0, shared: bool = False
    ) -> CollisionBody:
        """Add (or replace) body ``name`` with geometry ``mesh`` at ``pose`` (``shared``: see
        :class:`CollisionBody`; only for a body that no query body shares a mesh with)."""
        if name in self._bodies:
            self.remove(name)
        body = CollisionBody(mesh, pose, padding, shared)
        self._bodies[name] = body
        self._owner.update({id(g): name for g in body.geometries})
        self._side.update({id(g): (body, i) for i, g in enumerate(body.geometries)})
        self._manager = None
        return body

    def remove(self, name: str) -> None:
        """Remove body ``name`` (missing names are ignored)."""
        body = self._bodies.pop(name, None)
        if body is not None:
            for g in body.geometries:
                self._owner.pop(id(g), None)
                self._side.pop(id(g), None)
            self._manager = None

    def set_pose(self, name: str, pose: np.ndarray) -> None:
        """Move body ``name`` to ``pose`` (4x4)."""
        self._bodies[name].set_pose(pose)
        if self._manager is not None:
            self._manager.update()

    @property
    def manager(self) -> fcl.DynamicAABBTreeCollisionManager:
        """The broad-phase manager of every body (for queries with other FCL managers)."""
        return self._world_manager()

    def _world_manager(self) -> fcl.DynamicAABBTreeCollisionManager:
        if self._manager is None:
            self._manager = fcl.DynamicAABBTreeCollisionManager()
            self._manager.registerObjects([o for b in self._bodies.values() for o in b.objects])
            self._manager.setup()
        return self._manager

    def collides(self, query: CollisionBody) -> bool:
        """True when ``query`` (at its current pose) touches any body of the world."""
        data = fcl.CollisionData(fcl.CollisionRequest(), fcl.CollisionResult())
        c_callback_call(self._world_manager().collide, query.manager, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def colliding_with(self, query: CollisionBody, ignore: Iterable[str] = ()) -> list[str]:
        """Sorted names of the world bodies that ``query`` touches, minus ``ignore``.

        With a negative ``query.padding`` (a contact tolerance), a contact of one of the query's
        triangle pieces counts only when it is measured deeper than the tolerance.
        """
        return sorted(self.contact_depths(query, ignore, only_beyond=max(-query.padding, 0.0)))

    def contact_depths(
        self, query: CollisionBody, ignore: Iterable[str] = (), only_beyond=None, leave_out=None, along=None
    ) -> dict:
        """``{world body name: deepest measured penetration (m)}`` of ``query``'s contacts.

        ``only_beyond`` (m): keep only bodies penetrated deeper than it by a triangle piece of the
        query (box pieces are already shrunk by the padding: their contacts always count).
        ``leave_out``: ``{world body name: drop(points (n, 3)) -> (n,) bool}``: that body's contacts
        at those world points do not count (a screw's thread,
        :meth:`pr2_assembly.model.connections.ThreadPair.leave_out`).
        ``along`` (3,): the motion that brought the query here (a removal sweep's direction): a
        triangle pair of a face parallel to it and a face square to it is measured exactly
        (:func:`pr2_assembly.model.contact_depth.deepest_pair`).
        """
        request = fcl.CollisionRequest(num_max_contacts=MAX_CONTACTS, enable_contact=True)
        data = fcl.CollisionData(request, fcl.CollisionResult())
        c_callback_call(self._world_manager().collide, query.manager, data, fcl.defaultCollisionCallback)
        mine = {id(g): i for i, g in enumerate(query.geometries)}
        depths: dict[str, float] = {}
        pairs: dict[tuple, tuple] = {}  # triangle piece pairs: measured together, one batch a pair
        skip = set(ignore)
        sided = [(c, self._sides(c, query, mine)) for c in data.result.contacts]
        sided = [(c, sides) for c, sides in sided if sides is not None and sides[0] not in skip]
        if leave_out:
            sided = _without_left_out(sided, leave_out)
        for contact, sides in sided:
            name, query_piece, world_side, query_side = sides
            enough = only_beyond if only_beyond and query_piece.kind not in PRIMITIVES else 0.0
            first, second = world_side_order(contact, world_side, query_side)
            if first[0].kind in PRIMITIVES or second[0].kind in PRIMITIVES:
                depth = max(float(contact.penetration_depth), 0.0)
                if not enough or depth > enough:
                    depths[name] = max(depths.get(name, 0.0), depth)
                continue
            key = (id(first[0]), id(second[0]))
            entry = pairs.setdefault(key, (name, enough, first, second, [], []))
            entry[4].append(contact.b1)
            entry[5].append(contact.b2)
        work_clock.tick_geometry(_depth_units(len(data.result.contacts), len(pairs)))
        for name, enough, first, second, b1, b2 in pairs.values():
            if enough and depths.get(name, 0.0) > enough:
                continue  # already known to be too deep: no need to measure more pairs
            tris_1 = world_triangles(*first, np.array(b1))
            tris_2 = world_triangles(*second, np.array(b2))
            depth = deepest_pair(tris_1, tris_2, enough, first=bool(enough), along=along)
            if not enough or depth > enough:
                depths[name] = max(depths.get(name, 0.0), depth)
        return depths

    def _sides(self, contact, query: CollisionBody, mine: dict):
        """``(world body name, query piece, world (piece, pose), query (piece, pose))`` or None."""
        world_side = query_side = None
        for geometry in (contact.o1, contact.o2):
            if id(geometry) in mine:
                query_side = (query.pieces[mine[id(geometry)]], query.pose, geometry)
            elif id(geometry) in self._side:
                body, index = self._side[id(geometry)]
                world_side = (body.pieces[index], body.pose, geometry)
        if world_side is None or query_side is None:
            return None
        return self._owner[id(world_side[2])], query_side[0], world_side, query_side

    def pairwise_collisions(self, padding: float = 0.0) -> list[tuple[str, str]]:
        """All pairs of world bodies closer than ``-padding`` (i.e. interpenetrating beyond it)."""
        pairs = set()
        for name, body in self._bodies.items():
            probe = CollisionBody(body.pieces, body.pose, padding)
            for other in self.colliding_with(probe, ignore=[name]):
                pairs.add(tuple(sorted((name, other))))
        return sorted(pairs)


def _depth_units(contacts: int, pairs: int) -> int:
    """:func:`~pr2_assembly.model.work_clock.tick_geometry` units of a contact-depth call that
    sorted ``contacts`` and has ``pairs`` triangle-piece pairs to measure (at most: a pair
    skipped once a body is known too deep counts too)."""
    sorting = contacts // work_clock.CONTACTS_PER_UNIT
    return work_clock.CONTACT_DEPTH_UNITS + sorting + work_clock.DEPTH_PAIR_UNITS * pairs


def world_side_order(contact, side_a, side_b) -> tuple:
    """``((piece, pose) of contact.o1, (piece, pose) of contact.o2)`` from two labelled sides."""
    first, second = (side_a, side_b) if contact.o1 is side_a[2] else (side_b, side_a)
    return first[:2], second[:2]


def min_distance(body_a: CollisionBody, body_b: CollisionBody) -> float:
    """Smallest distance (m) between two bodies; 0 or negative when they touch."""
    best = np.inf
    request = fcl.DistanceRequest()
    for obj_a in body_a.objects:
        for obj_b in body_b.objects:
            best = min(best, fcl.distance(obj_a, obj_b, request, fcl.DistanceResult()))
    return float(best)


def _without_left_out(sided: list, leave_out: dict) -> list:
    """``sided`` ((contact, sides) pairs) without the contacts ``leave_out`` drops for their body.

    A contact lies where the two surfaces cross: for a pair of triangle pieces the middle of the
    triangles' crossing (:func:`crossing_points`), else FCL's contact position.
    """
    dropped = set()
    for name, drop in leave_out.items():
        mine = [k for k, (_, sides) in enumerate(sided) if sides[0] == name]
        if mine:
            points = _contact_points([sided[k] for k in mine])
            dropped.update(k for k, out in zip(mine, drop(points)) if out)
    return [item for k, item in enumerate(sided) if k not in dropped]


def _contact_points(sided: list) -> np.ndarray:
    """(n, 3) world points of ``sided``'s contacts, triangle pairs batched by their two pieces."""
    points = np.array([contact.pos for contact, _ in sided], float).reshape(-1, 3)
    batches: dict[tuple, tuple] = {}
    for k, (contact, (_, _, world_side, query_side)) in enumerate(sided):
        first, second = world_side_order(contact, world_side, query_side)
        if first[0].kind in PRIMITIVES or second[0].kind in PRIMITIVES:
            continue
        entry = batches.setdefault((id(first[0]), id(second[0])), (first, second, [], [], []))
        entry[2].append(k)
        entry[3].append(contact.b1)
        entry[4].append(contact.b2)
    for first, second, rows, b1, b2 in batches.values():
        tris_1, tris_2 = world_triangles(*first, np.array(b1)), world_triangles(*second, np.array(b2))
        points[rows] = crossing_points(tris_1, tris_2, points[rows])
    return points
