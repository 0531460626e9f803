"""Where the PR2 stands for a step: a base pose and torso height from which the arms reach it.

A *station* reaches a step when one grasp/arm choice of the arm planner (the object planner's
:func:`carriers`, in the arm planner's order) follows, with exact IK and no branch jump, both
straight ends of the part's path from it: the lift-off from the start along ``depart`` and
the insertion into the target along ``approach`` (:mod:`.step_reach` checks that). The
object planner then keeps the carrying wrist inside the reach for the transfer between them.

Candidates are sampled on rings around the step (the midpoint of pick and place), facing it,
at a few torso heights, cheapest first (travel from the current station); a candidate must
keep its robot body (:class:`RobotBody`) :data:`STAND_CLEARANCE_M` clear of the obstacles and
parts, and (the drive arriving with the torso where it was) :data:`DRIVE_CLEARANCE_M` clear at
the current torso height. Among the first few that reach the step, the one that also reaches the most of the
following steps wins, so that one station serves as many steps as it can.
Poses are 4x4 world arrays; planar poses ``(x, y, yaw)``; units m, rad.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from pr2_assembly.base_planning.robot_body import RobotBody
from pr2_assembly.base_planning.step_reach import StepReach, plan_worlds, station_key
from pr2_assembly.model import RobotSetup, Task
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.model.plan_types import Step
from pr2_assembly.robot.base import TORSO_SOFT_LIMITS_M, planar, planar_distance, planar_pose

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
KEEP_EXAMINED = 24
"""Reaching candidates a search with a ``keep`` test examines at most (see :func:`reachers`): a
pick station's place search costs about a second when it fails."""
LOOK_AHEAD = 6
YAW_COST_M = 0.2
"""Metres of travel one radian of turning is worth."""
STATION_MARGIN_M = 0.03
"""A new station is first sought where the reach filter passes with this margin (see
:data:`pr2_assembly.object_planning.reachability.PLANNING_MARGINS_M`): room for the transfer."""
TORSO_COST_M = 1.0
"""Metres of travel one metre of torso motion is worth (0.013 m/s: slow)."""


def base_world(task: Task, poses: dict, without: str | None = None) -> CollisionWorld:
    """Obstacles that stand above the floor, plus every part at ``poses`` (name -> (4, 4)) but
    ``without`` (a part's name: the one in hand).

    Inside a base plan (:func:`step_reach.plan_scenes`) the world of one task, poses and part
    left out is built once and shared, read only (:class:`SharedWorld`): a split step's searches
    built it 8 times, every part each time (the 32-board shelf: 428 worlds of 57 parts)."""
    running = plan_worlds()
    return _built(task, poses, without) if running is None else running.world(task, poses, without, _shared)


def _built(task: Task, poses: dict, without, world=None) -> CollisionWorld:
    world = CollisionWorld() if world is None else world
    for obstacle in task.obstacles:
        top = (obstacle.pose[:3, :3] @ obstacle.mesh.vertices.T)[2].max() + obstacle.pose[2, 3]
        if top > 1e-3:  # the floor carries the base: it is not an obstacle of it
            world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    for part in task.parts:
        world.add(part.name, part.mesh, poses.get(part.name, part.initial))
    if without is not None:  # added, then removed: the same bodies in the same order as before
        world.remove(without)
    return world


def _shared(task: Task, poses: dict, without) -> SharedWorld:
    world = _built(task, poses, without, SharedWorld())
    world.sealed = True
    return world


class SharedWorld(CollisionWorld):
    """A base world that a plan's searches share (:func:`base_world`): once built, changing it
    raises (a search that moved or removed a body would change the others' answers)."""

    sealed = False

    def add(self, *args, **kw):
        self._refuse()
        return super().add(*args, **kw)

    def remove(self, name: str) -> None:
        self._refuse()
        super().remove(name)

    def set_pose(self, name: str, pose) -> None:
        self._refuse()
        super().set_pose(name, pose)

    def _refuse(self) -> None:
        if self.sealed:
            raise RuntimeError("a base world shared by a plan's searches is read only")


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


def _reachers(*args, **kw) -> list:
    """Every item of :func:`reachers` (same arguments), as a list: a search that uses them all."""
    return list(reachers(*args, **kw))


def reachers(
    task: Task,
    reach: StepReach,
    current: RobotSetup,
    world: CollisionWorld,
    margin,
    arms=True,
    keep=None,
    **kw,
):
    """The first :data:`REACHERS` collision-free candidates that reach the step, cheapest first
    (``arms``: see :meth:`StepReach.label`; ``kw``: passed to :func:`candidates`). ``keep(robot,
    label)``: a candidate counts only if it also passes this (a pick station whose held part
    some place station reaches), among the first :data:`KEEP_EXAMINED` that reach.

    Each is found only when the one before has been used: a pick
    search drives from the first and stops there when the drive is found, and the eager list
    checked three more pick stations and their place searches for nothing (the 16-board
    shelf: 76 pick stations' place checks for 19 handoffs, each found at its first pick)."""
    found, examined = 0, 0
    stands = _Stands(current, world, reach.memo)
    stations = _remembered_candidates(task, reach, current, kw)
    for robot, may_pass in zip(stations, reach.may_pass(stations)):
        if not may_pass or not reach.near(robot) or not stands(robot):  # else surely no label
            continue
        label = reach.label(task, robot, margin, arms=arms)
        if not label:
            continue
        examined += 1
        if keep is None or keep(robot, label):
            found += 1
            yield robot, label
            if found == REACHERS:
                return
        if keep is not None and examined == KEEP_EXAMINED:
            return


def _remembered_candidates(task: Task, reach: StepReach, current: RobotSetup, kw: dict) -> list[RobotSetup]:
    """:func:`candidates` of the step, remembered in ``reach.memo``: a step's passes (two
    grasp sets, two margins; a pick search's three passes and its second round) ask the same
    list, and each built and sorted its 2,000 stations again (8 % of the 16-board shelf's
    base planning). Keyed by what :func:`candidates` reads but ``task.surfaces``: a memo
    belongs to the searches of one task (:func:`choose_station`'s, a carry search's), so a
    memo shared by two tasks with other surfaces would get the first one's list."""
    step = reach.step
    key = ("candidates", step.start.tobytes(), step.target.tobytes(), station_key(current),
           tuple(sorted(kw.items())))  # fmt: skip
    if key not in reach.memo:
        reach.memo[key] = candidates(task, step, current, **kw)
    return reach.memo[key]


class _Stands:
    """``stands(robot)``: the station's body keeps :data:`STAND_CLEARANCE_M` off ``world``, and
    :data:`DRIVE_CLEARANCE_M` as the drive arrives (torso as at ``current``); remembered in
    ``memo``: a step's passes ask the same candidates (32-board shelf: 323,074 body poses)."""

    def __init__(self, current: RobotSetup, world: CollisionWorld, memo: dict):
        self.current, self.world, self.memo = current, world, memo
        self.bodies: dict[float, RobotBody] = {}
        self.arriving: RobotBody | None = None

    def __call__(self, robot: RobotSetup) -> bool:
        key = ("stands", id(self.world), station_key(robot), float(self.current.torso_height))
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
