"""Where the PR2 stands for a step: a base pose and torso height from which the arms reach it.

A *station* reaches a step when one grasp/arm choice of the arm planner (the object planner's
:func:`carriers`, in the arm planner's order) follows, with exact IK and no branch jump, both
straight ends of the part's path from it: the lift-off from the start along ``depart`` and
the insertion into the target along ``approach``. The object planner then keeps the carrying
wrist inside the reach for the transfer between them.

Candidates are sampled on rings around the step (the midpoint of pick and place), facing it,
at a few torso heights, cheapest first (travel from the current station); a candidate must
keep its robot body (:class:`RobotBody`) :data:`STAND_CLEARANCE_M` clear of the obstacles and
parts, and (the drive arriving with the torso where it was) :data:`DRIVE_CLEARANCE_M` clear at
the current torso height. Among the first few that reach the step, the one that also reaches the most of the
following steps wins, so that one station serves as many steps as it can.
Poses are 4x4 world arrays; planar poses ``(x, y, yaw)``; units m, rad.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections import OrderedDict
from dataclasses import replace
from functools import lru_cache

import numpy as np

from pr2_assembly.arm_planning import candidates as grasp_candidates
from pr2_assembly.arm_planning import proposed_grasps
from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.base_planning.wrist_bound import WristBound
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.model.geometry import densify
from pr2_assembly.model.plan_types import Step
from pr2_assembly.object_planning import MIN_DEPART_M, MIN_INSERT_M, ArmScene, Carrier, carriers
from pr2_assembly.robot.base import (
    TORSO_SOFT_LIMITS_M,
    planar,
    planar_distance,
    planar_pose,
    torso_in_footprint,
)

STAND_CLEARANCE_M = 0.05
"""Distance kept between the standing robot (base, torso, arms at HOME) and everything else."""
DRIVE_CLEARANCE_M = 0.03
"""Distance kept between the driving robot and everything else (on top of the check step)."""
RADII_M = (0.45, 0.55, 0.65, 0.75, 0.85, 0.95)
"""Distances of candidate base origins from the step's midpoint."""
DIRECTIONS = 24
YAW_OFFSETS_RAD = (0.0, -0.35, 0.35)
SQUARE_DEPTHS_M = (0.6, 0.5, 0.7)
"""Distances of a square station behind the step's midpoint, facing a surface's nearest edge
(the paper's layout: the robot squarely in front of the table, the work about 0.6 m ahead)."""
SQUARE_LATERALS_M = (0.0, -0.1, 0.1, -0.2, 0.2)
EDGE_SLACK_M = 0.1
"""A surface edge this much (m) farther from the step than the nearest one is faced as well."""
TORSO_HEIGHTS_M = (TORSO_SOFT_LIMITS_M[0], 0.1, 0.2, TORSO_SOFT_LIMITS_M[1])
REACHERS = 4
"""Candidates that reach the step compared by how many later steps they also reach."""
LOOK_AHEAD = 6
YAW_COST_M = 0.2
"""Metres of travel one radian of turning is worth."""
ARM_LENGTH_M = 1.01
"""Bound on the shoulder-pan origin to tool point distance (0.1 + 0.4 + 0.321 + 0.18 m, arm stretched)."""
STATION_MARGIN_M = 0.03
"""A new station is first sought where the reach filter passes with this margin (see
:data:`pr2_assembly.object_planning.reachability.PLANNING_MARGINS_M`): room for the transfer."""
TORSO_COST_M = 1.0
"""Metres of travel one metre of torso motion is worth (0.013 m/s: slow)."""


def base_world(task: Task, poses: dict) -> CollisionWorld:
    """Obstacles that stand above the floor, plus every part at ``poses`` (name -> (4, 4))."""
    world = CollisionWorld()
    for obstacle in task.obstacles:
        top = (obstacle.pose[:3, :3] @ obstacle.mesh.vertices.T)[2].max() + obstacle.pose[2, 3]
        if top > 1e-3:  # the floor carries the base: it is not an obstacle of it
            world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    for part in task.parts:
        world.add(part.name, part.mesh, poses.get(part.name, part.initial))
    return world


@lru_cache(maxsize=64)
def _SHOULDERS_IN_FOOTPRINT(torso_height: float) -> np.ndarray:  # noqa: N802
    """Homogeneous shoulder-pan origins (4, 2) in base_footprint (torso_lift_link y = -+0.188).

    Cached per torso height (a handful of them): the URDF walk cost more than the reach bound
    it serves. Read-only."""
    shoulders = torso_in_footprint(torso_height) @ np.array(
        [[0.0, 0.0], [-0.188, 0.188], [0.0, 0.0], [1.0, 1.0]]
    )
    shoulders.flags.writeable = False
    return shoulders


_PROPOSALS: OrderedDict = OrderedDict()
PROPOSAL_CACHE = 32
"""Grasp proposal sets kept (a base plan asks for each part's several times; equal legs share one)."""


def _proposed(part, pose: np.ndarray) -> tuple:
    """:func:`proposed_grasps` of ``part`` at ``pose`` (4, 4), remembered: they depend only on the
    mesh (its bytes) and the world's up in the part frame (computed as they compute it)."""
    mesh = part.mesh
    shape = hashlib.sha1(np.ascontiguousarray(mesh.vertices, dtype=float).tobytes())
    shape.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    up = np.asarray(pose, dtype=float)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    key = (shape.hexdigest(), up.tobytes())
    if key not in _PROPOSALS:
        _PROPOSALS[key] = proposed_grasps(part, pose)
        while len(_PROPOSALS) > PROPOSAL_CACHE:
            _PROPOSALS.popitem(last=False)
    _PROPOSALS.move_to_end(key)
    return _PROPOSALS[key]


def _straight(pose: np.ndarray, direction, length: float, outward: bool) -> np.ndarray:
    """Poses (N, 4, 4) along a straight line at ``pose``: away along ``direction`` or into it."""
    other = pose.copy()
    other[:3, 3] += (1.0 if outward else -1.0) * length * np.asarray(direction, dtype=float)
    ends = [pose, other] if outward else [other, pose]
    return np.asarray(densify(ends, 0.01, 0.02))


def reaches(task: Task, robot: RobotSetup, step: Step) -> str:
    """Label of the first grasp/arm choice that follows both straight ends of ``step`` from
    ``robot``'s station, ``""`` when none does (the object planner's carriers at that station)."""
    station = replace(task, robot=robot)
    lift, insert = _ends(step)
    for carrier in carriers(station, step.part, [lift[0], lift[-1], insert[0], insert[-1]]):
        if carrier.verify(station, lift).success and carrier.verify(station, insert).success:
            return carrier.label
    return ""


def _ends(step: Step) -> tuple[np.ndarray, np.ndarray]:
    lift = _straight(step.start, step.depart, MIN_DEPART_M + 0.02, outward=True)
    insert = _straight(step.target, step.approach, MIN_INSERT_M + 0.03, outward=False)
    return lift, insert


class StepReach:
    """:func:`reaches` for one step at many stations, with the station-independent work done once.

    The grasp/arm choices (the arm planner's candidates, holdability included) do not depend on
    where the robot stands, only the reach filter and the IK do. ``proposals``: also the grasps
    proposed on the mesh (slow to build; tried when the listed grasps reach from nowhere).
    """

    def __init__(
        self,
        task: Task,
        step: Step,
        proposals: bool = False,
        poses: dict | None = None,
        kept: bool = False,
        memo: dict | None = None,
    ):
        self.step, self.lift, self.insert = step, *_ends(step)
        self.poses = poses or {}
        self.memo = {} if memo is None else memo  # see _tracks: shared by one step's searches
        self.kept = kept  # the part stays in hand at the target (the pick half of pick, drive, place)
        part = task.part(step.part)
        self.fixed = np.array([self.lift[0], self.lift[-1], self.insert[0], self.insert[-1]])
        sets = [part.grasps] if part.grasps or part.squeezes else []  # squeezes: in candidates
        if (proposals or not part.grasps) and not part.squeezes:
            sets.append(_proposed(part, step.start))
        self.carriers = [
            Carrier(c.label, dict(c.grasps))
            for grasps in sets
            for c in grasp_candidates(task, part, grasps, self.fixed)[0]
        ]
        keys = [_carrier_key(c) for c in self.carriers]  # the reach filter: station-free part once
        self.bound = WristBound(self.carriers, self.fixed, self.memo, keys)
        self.radius = float(np.linalg.norm(part.mesh.vertices, axis=1).max())
        self._scene: tuple[Task, ArmScene] | None = None  # (task, its scene): see arm_scene

    def near(self, robot: RobotSetup) -> bool:
        """Cheap bound: both ends lie within an arm's length of a shoulder (else surely out of reach)."""
        shoulders = robot.base_pose @ _SHOULDERS_IN_FOOTPRINT(robot.torso_height)
        for pose in (self.step.start, self.step.target):
            gaps = np.linalg.norm(shoulders[:3].T - pose[:3, 3], axis=1)
            if gaps.min() > ARM_LENGTH_M + self.radius:
                return False
        return True

    def label(self, task: Task, robot: RobotSetup, margin_m: float | None = None, arms: bool = False) -> str:
        """As :func:`reaches`; ``margin_m``: the reach filter must pass with this margin (m);
        ``arms``: the arm must also clear the scene (parts at ``poses``) along both lines, and
        approach the grasp and retreat from the release (the object planner's :class:`ArmScene`)."""
        found = self.match(task, robot, margin_m, arms)
        return found[0].label if found else ""

    def match(self, task: Task, robot: RobotSetup, margin_m=None, arms: bool = False, only: str = ""):
        """``(carrier, lift, insert)`` of the first choice that reaches (see :meth:`label`), or None.

        ``lift`` and ``insert`` are the IK tracks (``PathCheck``, ``q[side]`` (N, 7) rad) of the
        two straight lines; ``only``: the one carrier of that label (a part already in hand).
        """
        if not self.near(robot):
            return None
        station = replace(task, robot=robot)
        for index, carrier in enumerate(self.carriers):
            if only and carrier.label != only:
                continue
            if not self.bound.passes(station, index, margin_m):  # the carrier's reach filter
                continue
            lift, insert = self._tracks(station, carrier)
            if not (lift.success and insert.success):
                continue
            if not arms or self._arms_ok(task, robot, carrier, lift, insert, only):
                return carrier, lift, insert
        return None

    def _tracks(self, station: Task, carrier: Carrier) -> tuple:
        """The carrier's IK tracks of both lines from ``station``'s robot, remembered in
        :attr:`memo` (a step's station search asks each candidate again at every reach margin
        and grasp set, and a failing step tries them all: the same tracks, the same answer)."""
        key = ("ik", _station_key(station.robot), _carrier_key(carrier))
        if key not in self.memo:
            self.memo[key] = (carrier.verify(station, self.lift), carrier.verify(station, self.insert))
        return self.memo[key]

    def _arms_ok(self, task: Task, robot: RobotSetup, carrier: Carrier, lift, insert, only: str) -> bool:
        """:meth:`_arms_clear`, remembered in :attr:`memo` as :meth:`_tracks` is."""
        key = ("arms", _station_key(robot), _carrier_key(carrier), bool(only), self.kept)
        if key not in self.memo:
            self.memo[key] = self._arms_clear(task, robot, carrier, lift, insert, bool(only))
        return self.memo[key]

    def arm_scene(self, task: Task, robot: RobotSetup) -> ArmScene:
        """The arm planner's scene of ``task`` (parts at :attr:`poses`) with ``robot`` standing
        there: built once per task and re-stood at each candidate station (the BVHs of every
        part and obstacle were built again for every candidate: N parts, N steps, N^2)."""
        parts = tuple(replace(p, initial=self.poses.get(p.name, p.initial)) for p in task.parts)
        stood = replace(task, robot=robot, parts=parts)
        if self._scene is None or self._scene[0] is not task:
            self._scene = (task, ArmScene(stood))
        else:
            self._scene[1].stand(stood)
        return self._scene[1]

    def _arms_clear(self, task: Task, robot: RobotSetup, carrier: Carrier, lift, insert, held=False) -> bool:
        """The arm clear along both lines, with its approach and retreat; ``held``: the part is
        in hand already (pick, drive, place), so only the retreat from the release counts;
        :attr:`kept`: it stays in hand, so only the approach to the grasp counts."""
        scene = self.arm_scene(task, robot)
        poses = np.concatenate([self.lift, self.insert])
        track = {s: np.vstack([lift.q[s], insert.q[s]]) for s in carrier.grasps}
        if not held and not self.kept:
            return scene.check(self.step.part, poses, carrier.grasps, track).success
        if self.kept:  # no release at the carry pose: only the approach to the grasp counts
            first = {s: q[:1] for s, q in track.items()}
            return bool(
                scene.collisions(self.step.part, poses, carrier.grasps, track).success
                and scene.escapes(self.step.part, poses[:1], carrier.grasps, first).success
            )
        if not scene.collisions(self.step.part, poses, carrier.grasps, track).success:
            return False
        last = {s: q[-1:] for s, q in track.items()}  # the escape at the target only
        return scene.escapes(self.step.part, poses[-1:], carrier.grasps, last).success


def _station_key(robot: RobotSetup) -> tuple:
    return (np.asarray(robot.base_pose, dtype=float).tobytes(), float(robot.torso_height))


def _carrier_key(carrier: Carrier) -> tuple:
    return tuple(
        (side, g.name, np.asarray(g.tool_in_part, dtype=float).tobytes(), float(g.width))
        for side, g in sorted(carrier.grasps.items())
    )


def candidates(task: Task, step: Step, current: RobotSetup, laterals=SQUARE_LATERALS_M) -> list[RobotSetup]:
    """Stations for ``step``: square in front of a surface under it first (shifted sideways by
    ``laterals``, m), then on rings facing it; each set cheapest first from ``current``."""
    centre = 0.5 * (step.start[:2, 3] + step.target[:2, 3])
    heights = sorted({round(current.torso_height, 4), *TORSO_HEIGHTS_M})
    square = [
        _station(centre - depth * np.array(normal) + lateral * np.array((-normal[1], normal[0])), yaw, torso)
        for surface in task.surfaces
        if surface.holds(step.start[:3, 3]) or surface.holds(step.target[:3, 3])
        for normal, yaw in _edge_normals(surface, centre)
        for depth, lateral, torso in itertools.product(SQUARE_DEPTHS_M, laterals, heights)
    ]
    ring = [
        _station(centre + radius * np.array((math.cos(a), math.sin(a))), a + math.pi + offset, torso)
        for radius, a, offset, torso in itertools.product(
            RADII_M, np.arange(DIRECTIONS) * 2.0 * math.pi / DIRECTIONS, YAW_OFFSETS_RAD, heights
        )
    ]
    return _cheapest(square, current) + _cheapest(ring, current)


def _station(xy, yaw: float, torso: float) -> RobotSetup:
    return RobotSetup(planar_pose(float(xy[0]), float(xy[1]), float(yaw)), float(torso))


def _edge_normals(surface, centre) -> list[tuple[tuple[float, float], float]]:
    """Inward normals (unit (2,)) and facing yaws of the surface edges nearest ``centre`` (those
    within :data:`EDGE_SLACK_M` of the nearest, nearest first: near a corner, both sides)."""
    (x0, y0), (x1, y1) = surface.lower, surface.upper
    edges = [
        (centre[0] - x0, (1.0, 0.0), 0.0),
        (x1 - centre[0], (-1.0, 0.0), math.pi),
        (centre[1] - y0, (0.0, 1.0), math.pi / 2),
        (y1 - centre[1], (0.0, -1.0), -math.pi / 2),
    ]
    nearest = min(e[0] for e in edges)
    return [
        (normal, yaw)
        for gap, normal, yaw in sorted(edges, key=lambda e: e[0])
        if gap <= nearest + EDGE_SLACK_M
    ]


def _cheapest(stations: list[RobotSetup], current: RobotSetup, extra=None) -> list[RobotSetup]:
    """``stations`` by cost of getting there from ``current`` (m), plus ``extra(station)`` (m)."""
    here = planar(current.base_pose)

    def cost(robot: RobotSetup) -> float:
        travel, turn = planar_distance(here, planar(robot.base_pose))
        moved = travel + YAW_COST_M * turn + TORSO_COST_M * abs(robot.torso_height - current.torso_height)
        return moved + (extra(robot) if extra else 0.0)

    return sorted(stations, key=cost)


def choose_station(
    task: Task, steps: list[Step], k: int, current: RobotSetup, poses: dict
) -> tuple[RobotSetup, str] | None:
    """The station for step ``k`` (and its carrier label), or None when no candidate reaches it.

    ``poses``: where every part is before step ``k`` (name -> (4, 4)).
    """
    later: dict[int, StepReach] = {}
    world, memo = base_world(task, poses), {}
    for proposals in (False, True):  # the listed grasps' tracks are asked again with the proposals
        reach = StepReach(task, steps[k], proposals, poses, memo=memo)
        for margin in (STATION_MARGIN_M, None):
            found = _reachers(task, reach, current, world, margin)
            if found:
                return max(found, key=lambda item: _served(task, steps, k, item[0], later))
    return None


def _reachers(
    task: Task, reach: StepReach, current: RobotSetup, world: CollisionWorld, margin, arms=True, **kw
):
    """The first :data:`REACHERS` collision-free candidates that reach the step, cheapest first
    (``arms``: see :meth:`StepReach.label`; ``kw``: passed to :func:`candidates`)."""
    found = []
    stands = _Stands(current, world, reach.memo)
    for robot in candidates(task, reach.step, current, **kw):
        if not reach.near(robot) or not stands(robot):
            continue
        label = reach.label(task, robot, margin, arms=arms)
        if label:
            found.append((robot, label))
            if len(found) == REACHERS:
                break
    return found


class _Stands:
    """``stands(robot)``: the station's body keeps :data:`STAND_CLEARANCE_M` off ``world``, and
    :data:`DRIVE_CLEARANCE_M` as the drive arrives (torso as at ``current``); remembered in
    ``memo``: a step's passes ask the same candidates (32-board shelf: 323,074 body poses)."""

    def __init__(self, current: RobotSetup, world: CollisionWorld, memo: dict):
        self.current, self.world, self.memo = current, world, memo
        self.bodies: dict[float, RobotBody] = {}
        self.arriving: RobotBody | None = None

    def __call__(self, robot: RobotSetup) -> bool:
        key = ("stands", id(self.world), _station_key(robot), float(self.current.torso_height))
        if key not in self.memo:
            self.memo[key] = self._stands(robot)
        return self.memo[key]

    def _stands(self, robot: RobotSetup) -> bool:
        if robot.torso_height not in self.bodies:  # one body per torso height, re-posed
            self.bodies[robot.torso_height] = RobotBody(robot.torso_height, STAND_CLEARANCE_M)
        if self.bodies[robot.torso_height].set_pose(robot.base_pose).collides(self.world):
            return False
        if robot.torso_height == self.current.torso_height:
            return True
        self.arriving = self.arriving or RobotBody(self.current.torso_height, DRIVE_CLEARANCE_M)
        return not self.arriving.set_pose(robot.base_pose).collides(self.world)  # torso kept


def _served(task: Task, steps: list[Step], k: int, robot: RobotSetup, later: dict) -> int:
    """How many steps after ``k`` in a row ``robot``'s station also reaches (listed grasps)."""
    count = 0
    for j in range(k + 1, min(len(steps), k + 1 + LOOK_AHEAD)):
        reach = later.setdefault(j, StepReach(task, steps[j]))
        if not reach.label(task, robot, STATION_MARGIN_M):
            break
        count += 1
    return count
