"""The PR2 as a rigid planar body for base placement and driving: footprint, torso, arms, held part.

While the base stands or drives, the arms hold still (the arm plan of every station starts and
ends with them at HOME; a pick, drive, place drive holds the part with the picking arm where the
pick left it), so the robot is one rigid body in ``base_footprint``: the base box of
:mod:`pr2_assembly.robot.base` (bottom on the floor), the torso box of the URDF at the torso
height, the simulator's arm primitives at their configuration, and a held part's mesh pieces.
FCL checks it against the obstacles and the resting parts; :meth:`RobotBody.clearance` is FCL's
estimate of the smallest distance to any of them. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import math
from functools import lru_cache

import fcl
import numpy as np
import trimesh

from pr2_assembly.model.collision import PRIMITIVES, CollisionBody, CollisionWorld
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.interrupts import c_callback_call
from pr2_assembly.robot import base, robot_model
from pr2_assembly.robot.arm_collision import arm_links, link_shapes
from pr2_assembly.robot.base import torso_in_footprint
from pr2_assembly.robot.kinematics import ArmKinematics


def _shapes(torso_height: float, padding_m: float, arms=None, held=None) -> list[tuple]:
    """(FCL geometry, pose in base_footprint, the piece's vertices (V, 3) or None for a primitive)
    of every piece of the body (see :class:`RobotBody`)."""
    sx, sy, sz = base.BASE_SIZE_M
    # grown sideways only, 1 mm off the floor: standing on the floor is not a collision
    shapes = [(fcl.Box(sx + 2 * padding_m, sy + 2 * padding_m, sz - 1e-3), _lift(sz / 2 + 5e-4), None)]
    torso = torso_in_footprint(torso_height)
    shapes += [(s.geometry, torso @ s.offset, None) for s in link_shapes("torso_lift_link", padding_m)]
    for side in ARMS:
        q, gap = (arms or {}).get(side, (robot_model.home(side), 0.0))
        links = _kinematics(side).link_poses(np.asarray(q, dtype=float), gap)
        for shape in (s for link in arm_links(side) for s in link_shapes(link, padding_m)):
            shapes.append((shape.geometry, torso @ links[shape.link] @ shape.offset, None))
    if held is not None:
        mesh, in_footprint = held
        body = CollisionBody(mesh, padding=padding_m)
        for geometry, piece in zip(body.geometries, body.pieces):
            # a primitive's own bound: a padded or fitted one reaches past its hull's vertices
            vertices = None if piece.kind in PRIMITIVES else np.asarray(piece.mesh.vertices)
            shapes.append((geometry, in_footprint @ piece.pose, vertices))
    return shapes


def _grown(geometry, radius_m: float, up: np.ndarray):
    """A primitive that holds every point within ``radius_m`` (m) *horizontally* of it: its
    Minkowski sum with a horizontal disc of that radius. ``up`` (3,): base_footprint's z (the
    vertical) in the piece's frame.

    The disc's points reach ``radius_m * sqrt(1 - up_i**2)`` along the piece's axis i (its
    support there), so a box grows by that on each side of each axis: an upright box (the base,
    the torso) sideways by the radius and not at all in z (the base stays off the floor, a held
    board over a table keeps its gap). A cylinder grows along its axis by the same rule and in
    radius by the whole radius (a horizontal move's part across the axis is at most that long);
    a sphere by the radius."""
    reach = radius_m * np.sqrt(np.clip(1.0 - np.asarray(up, dtype=float) ** 2, 0.0, 1.0))
    if isinstance(geometry, fcl.Box):
        return fcl.Box(*(np.asarray(geometry.side, dtype=float) + 2 * reach))
    if isinstance(geometry, fcl.Cylinder):  # FCL's cylinder axis is its z
        return fcl.Cylinder(geometry.radius + radius_m, geometry.lz + 2 * reach[2])
    if isinstance(geometry, fcl.Sphere):
        return fcl.Sphere(geometry.radius + radius_m)
    raise TypeError(f"{type(geometry).__name__} does not grow")


def _bounding_box(vertices: np.ndarray) -> tuple:
    """(FCL box, its centre frame (4, 4)) holding the points (V, 3), in their frame: the oriented
    bounding box, or the axis-aligned one for points on a line (trimesh cannot orient those)."""
    if np.linalg.matrix_rank(vertices - vertices.mean(axis=0), tol=1e-9) < 2:
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        centre = np.eye(4)
        centre[:3, 3] = (low + high) / 2
        return fcl.Box(*(high - low)), centre
    to_box, extents = trimesh.bounds.oriented_bounds(vertices)
    return fcl.Box(*extents), np.linalg.inv(to_box)


def _horizontal_reach(geometry, pose: np.ndarray, vertices) -> float:
    """Bound (m) on the horizontal distance from base_footprint's z axis of a piece's points:
    its vertices, or its primitive's bounding sphere around its centre ``pose`` (4, 4)."""
    if vertices is not None:
        points = vertices @ pose[:3, :3].T + pose[:3, 3]
        return float(np.linalg.norm(points[:, :2], axis=1).max())
    if isinstance(geometry, fcl.Box):
        sphere = 0.5 * float(np.linalg.norm(geometry.side))
    elif isinstance(geometry, fcl.Cylinder):
        sphere = math.hypot(geometry.radius, 0.5 * geometry.lz)
    elif isinstance(geometry, fcl.Sphere):
        sphere = float(geometry.radius)
    else:
        raise TypeError(f"no reach bound for {type(geometry).__name__}")
    return float(np.linalg.norm(pose[:2, 3])) + sphere


@lru_cache(maxsize=2)
def _kinematics(side: str) -> ArmKinematics:
    return ArmKinematics(side)


def _lift(z: float) -> np.ndarray:
    """A translation (4, 4) by ``z`` (m) along z."""
    pose = np.eye(4)
    pose[2, 3] = z
    return pose


class RobotBody:
    """The robot at one torso height, posed on the floor; queries against a :class:`CollisionWorld`.

    Parameters
    ----------
    torso_height : float
        torso_lift_joint (m).
    padding_m : float
        Growth of every piece (m, the base box sideways only; a held part's box pieces): the
        clearance kept while standing or driving.
    arms : dict of str -> ((7,) ndarray, float), optional
        Side -> (joint configuration in rad, finger gap in m) of the arms not at HOME.
    held : (trimesh.Trimesh, (4, 4) ndarray), optional
        A held part's mesh and its pose in base_footprint.
    """

    def __init__(self, torso_height: float, padding_m: float = 0.0, arms=None, held=None):
        self.torso_height = float(torso_height)
        shapes = _shapes(self.torso_height, padding_m, arms, held)
        self.reach_m = max(_horizontal_reach(*shape) for shape in shapes)
        """Bound (m) on any point's horizontal distance from base_footprint's origin."""
        self._place([geometry for geometry, _, _ in shapes], np.stack([offset for _, offset, _ in shapes]))
        self._vertices = [vertices for _, _, vertices in shapes]  # of triangle pieces; else None
        self._boxed: tuple | None = None  # (geometries, offsets), triangle pieces as boxes (grown)

    def _place(self, geometries: list, offsets: np.ndarray) -> None:
        """FCL objects and their manager for ``geometries`` at ``offsets`` (N, 4, 4) in base_footprint."""
        self.geometries, self._offsets = geometries, offsets
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g in geometries]
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()

    def _boxed_pieces(self) -> tuple[list, np.ndarray]:
        """The body's geometries and offsets, each triangle piece (a held part's convex or mesh
        piece, which padding does not grow) replaced by its oriented bounding box, which holds it."""
        if self._boxed is None:
            geometries, offsets = list(self.geometries), self._offsets.copy()
            for k, vertices in enumerate(self._vertices):
                if vertices is not None and isinstance(geometries[k], fcl.BVHModel):
                    geometries[k], centre = _bounding_box(vertices)
                    offsets[k] = offsets[k] @ centre
            self._boxed = geometries, offsets
        return self._boxed

    def grown(self, radius_m: float) -> RobotBody:
        """A copy grown by ``radius_m`` (m) horizontally: it holds this body at every planar pose
        that moves no point of it ``radius_m`` or farther (see :class:`PlanarValidity`).

        Why that is enough and sound: the drive is planar (x, y and a yaw about the vertical z
        of base_footprint), so such a pose moves every point horizontally by less than
        ``radius_m`` and not at all in z: the body there lies inside its Minkowski sum with a
        horizontal disc of radius ``radius_m``, the set of every such pose's body included. Each
        piece is grown to hold its own sum (:func:`_grown`): which way a piece grows comes from
        its kind (box, cylinder, sphere) and its orientation (its offset's rotation: where the
        vertical lies in its frame, the same at every planar pose), not from its place in the
        list. A triangle piece (a held part's convex or mesh piece) is first replaced by its
        oriented bounding box, which holds it. A union of pieces each holding its piece's sum
        holds the body's sum: the grown body is never smaller than the true swept set. Nothing
        grows vertically more than a horizontal move needs (an upright box not at all): the
        base box stays off the floor, and a held part carried close above a table still proves
        a neighbourhood. Shares nothing that moves; the held part is not decomposed again."""
        assert radius_m > 0.0, radius_m  # a radius proves poses free: none is a bug
        geometries, offsets = self._boxed_pieces()
        copy = object.__new__(RobotBody)
        copy.torso_height = self.torso_height
        ups = offsets[:, 2, :3]  # row 2 of each rotation: the vertical in the piece's frame
        grown = [_grown(g, radius_m, up) for g, up in zip(geometries, ups)]
        copy.reach_m = max(_horizontal_reach(g, o, None) for g, o in zip(grown, offsets))
        copy._place(grown, offsets)
        copy._vertices, copy._boxed = [None] * len(grown), None
        return copy

    def set_pose(self, pose: np.ndarray) -> RobotBody:
        """Place base_footprint at ``pose`` (4, 4); returns self."""
        # one batched product, and rotation and translation set directly: building an
        # fcl.Transform per piece was most of a drive's validity check
        for obj, frame in zip(self.objects, pose @ self._offsets):
            obj.setRotation(frame[:3, :3])
            obj.setTranslation(frame[:3, 3])
        self.manager.update()
        return self

    def collides(self, world: CollisionWorld) -> bool:
        """True when the body touches a body of ``world``."""
        data = fcl.CollisionData(fcl.CollisionRequest(), fcl.CollisionResult())
        c_callback_call(world.manager.collide, self.manager, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def clearance(self, world: CollisionWorld) -> float:
        """FCL's estimate of the smallest distance (m) from the body to ``world`` (0 or less when
        touching). Not a bound: FCL's box-box distance (GJK of libccd, the solver python-fcl
        uses) can read too far, e.g. 15.7 mm for a 5 mm gap (flexible-collision-library/fcl#508);
        :meth:`collides` is not affected by fcl#508."""
        data = fcl.DistanceData()
        c_callback_call(world.manager.distance, self.manager, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)


TRUSTED_DISTANCE_M = 1e-3
"""Margin (m) kept below a measured clearance when choosing the radius to prove (see
:class:`PlanarValidity`); at or below it the collision query decides, as it always did."""
GROWN_RADII_M = (0.16, 0.08, 0.04, 0.02, 0.01, 0.005)
"""Radii (m) of the grown bodies a free neighbourhood is proven with, largest first."""
FREE_POSES = 256
"""Proven free poses remembered (the latest ones: an edge's checks lie close together)."""


class PlanarValidity:
    """``valid(x, y, yaw)``: does ``body`` at that planar pose keep off ``world``? Answers as the
    collision query does, with fewer queries.

    A planar move by ``(dx, dy, dyaw)`` moves no point of the body farther (horizontally) than
    ``hypot(dx, dy) + reach * |dyaw|`` (:attr:`RobotBody.reach_m`). So when the body grown by
    ``r`` (:meth:`RobotBody.grown`) is free at a pose, the body is free at every pose that moves
    it less than ``r``: such poses of a remembered one are answered without FCL. A pose outside
    every neighbourhood is measured: its FCL clearance only picks ``r`` (the largest of
    :data:`GROWN_RADII_M` under it by :data:`TRUSTED_DISTANCE_M`), the grown body's collision
    query proves it; if none is proven the body's own collision query answers. The clearance
    is no proof by itself: FCL's box-box distances can read too far (fcl#508), and a pose
    taken as free on it alone could lie centimetres inside a box. The edge checks of a drive
    (1 cm of body motion apart) mostly fall in proven neighbourhoods.
    """

    def __init__(self, body: RobotBody, world: CollisionWorld, capacity: int = FREE_POSES):
        self.body, self.world = body, world
        self._free = np.full((capacity, 4), np.nan)  # x (m), y (m), yaw (rad), proven radius (m)
        self._next = 0
        self._last: tuple | None = None
        self._grown: dict[float, RobotBody] = {}  # radius -> grown body, built when first tried
        self.queries = self.measured = 0

    def _covers(self, row, x: float, y: float, yaw: float) -> bool:
        """Does the remembered free pose ``row`` (x, y, yaw, proven radius) cover this one?"""
        turn = abs((row[2] - yaw + math.pi) % (2.0 * math.pi) - math.pi)
        return math.hypot(row[0] - x, row[1] - y) + self.body.reach_m * turn < row[3]

    def _remembered(self, x: float, y: float, yaw: float) -> bool:
        if self._last is not None and self._covers(self._last, x, y, yaw):
            return True  # the last covering pose first, in plain floats: most queries stop here
        free = self._free
        turn = np.abs((free[:, 2] - yaw + math.pi) % (2.0 * math.pi) - math.pi)
        moved = np.hypot(free[:, 0] - x, free[:, 1] - y) + self.body.reach_m * turn
        hits = np.flatnonzero(moved < free[:, 3])  # unused rows are NaN
        if hits.size:
            self._last = tuple(free[hits[0]].tolist())
        return bool(hits.size)

    def _proven_radius(self, pose: np.ndarray) -> float:
        """The largest radius (m) under the measured clearance whose grown body is free at
        ``pose`` (4, 4), or 0 when none is (``self.body`` is at ``pose``)."""
        below = self.body.clearance(self.world) - TRUSTED_DISTANCE_M
        for radius in (r for r in GROWN_RADII_M if r < below):
            if radius not in self._grown:
                self._grown[radius] = self.body.grown(radius)
            if not self._grown[radius].set_pose(pose).collides(self.world):
                return radius
        return 0.0

    def __call__(self, x: float, y: float, yaw: float) -> bool:
        self.queries += 1
        if self._remembered(x, y, yaw):
            return True
        self.measured += 1
        pose = base.planar_pose(x, y, yaw)
        self.body.set_pose(pose)
        radius = self._proven_radius(pose)
        if radius == 0.0:
            return not self.body.collides(self.world)
        self._free[self._next] = self._last = x, y, yaw, radius
        self._next = (self._next + 1) % len(self._free)
        return True
