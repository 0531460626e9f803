"""Reach of a robot that drives round a work surface: the layout's stations (make_task for a
scene whose robot has a base, :class:`StationReach`). Poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.grasp_reach import STATION_TORSO_M, ReachModel
from pr2_assembly.authoring.layout_surfaces import EDGE_YAWS
from pr2_assembly.base_planning import STAND_CLEARANCE_M, RobotBody
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.ordering import quantised
from pr2_assembly.robot.base import planar_pose, torso_in_footprint

STATION_STANDOFF_M = 0.42  # base origin behind the edge: half the 0.67 m base, 5 cm, a margin
STATION_EDGE_REACH_M = 0.55  # parts farther from an edge are not worked from it
STATION_CLOSER_M = (0.32, 0.22, 0.12)
"""Nearer standoffs tried where the robot's body (base, torso, arms at HOME) stands
:data:`STAND_CLEARANCE_M` clear of the scene's obstacles: its base under a table's top, as the
base planner's stations may stand; the nearest clear one is a station too, and reaches that much
farther in."""
STATION_LATERALS_M = (0.0, -0.15, 0.15)
BASE_HALF_M = 0.34  # half the PR2 base's 0.668 m side
TIER_CACHE_SIZE = 4096
"""Part positions whose station tiers are remembered (they depend on the position alone, and a
layout asks for each grid point's once for every resting option and hold tried there)."""


class StationReach(ReachModel):
    """Reach of a robot that drives round a work surface: IK from stations facing its edges.

    A station stands square to an edge the part is within reach of, its base origin
    :data:`STATION_STANDOFF_M` back from the edge (the PR2's base clear of the table), level
    with the part along the edge or :data:`STATION_LATERALS_M` to either side, at the torso
    heights :data:`STATION_TORSO_M` (as the base planner's stations square to a surface stand,
    at the torso heights it tries). Given the scene's ``obstacles``, the nearest of
    :data:`STATION_CLOSER_M` at which the robot's body stands clear of them is a station too
    (its base under the table's top), and it works
    :data:`STATION_EDGE_REACH_M` plus the nearer standoff's gain into the surface; the layout
    takes a hold from one only where none works from the usual ones (:meth:`tiers`). The start
    torso (``torso``) still orders a pair's hands.

    Parameters
    ----------
    torso : (4, 4) ndarray
        torso_lift_link at the robot's start.
    lower, upper : (2,) array_like
        The surface's (x, y) corners (m).
    workspace : ((3,), (3,))
        The task's workspace: stations whose base would leave it are not used.
    obstacles : CollisionWorld, optional
        The scene's obstacles that stand above the floor (the base planner's
        :func:`pr2_assembly.base_planning.base_world` of the scene without its parts).
    others : sequence of ((2,), (2,))
        The (x, y) corners of further surfaces parts are laid on (:mod:`.layout_surfaces`): a
        part over one of them is reached from stations facing its edges, any other from the
        work surface's.
    """

    fixed_base = False

    def __init__(
        self, torso: np.ndarray, lower, upper, workspace, obstacles: CollisionWorld | None = None, others=()
    ):
        super().__init__(torso)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.others = [tuple(np.asarray(c, float) for c in corners) for corners in others]
        self.room = (np.asarray(workspace[0][:2]) + BASE_HALF_M, np.asarray(workspace[1][:2]) - BASE_HALF_M)
        self._lifts = [torso_in_footprint(h) for h in STATION_TORSO_M]
        self.obstacles = obstacles
        self._bodies = [RobotBody(h, STAND_CLEARANCE_M) for h in STATION_TORSO_M]
        self._stood: dict[tuple, bool] = {}
        self._tiered: dict[bytes, list] = {}  # see tiers
        self._edge_cache: dict[tuple, list] = {}  # see _edge_stations

    def torsos(self, part_pose: np.ndarray) -> list[np.ndarray]:
        """Every station's inverse torso frame (4, 4) at ``part_pose``: both :meth:`tiers`."""
        return [t for tier in self.tiers(part_pose) for t in tier]

    def tiers(self, part_pose: np.ndarray) -> list[list[np.ndarray]]:
        """The stations at the scene's standoff, then the nearer ones: a hold is taken from a
        nearer station (less room to drive in) only where none works from the usual ones, so
        whatever those reached is laid out as before. Remembered by the part's (x, y) bits
        (read-only lists: the same answer as a fresh build)."""
        key = part_pose[:2, 3].tobytes()
        found = self._tiered.get(key)
        if found is None:
            if len(self._tiered) >= TIER_CACHE_SIZE:
                self._tiered.clear()
            found = self._tiered[key] = self._tiers_at(*part_pose[:2, 3])
        return found

    def _tiers_at(self, x: float, y: float) -> list[list[np.ndarray]]:
        """:meth:`tiers` of a part at (x, y) (m), built."""
        lower, upper = self._under(x, y)
        distances = (x - lower[0], upper[0] - x, y - lower[1], upper[1] - y)
        points = ((lower[0], y), (upper[0], y), (x, lower[1]), (x, upper[1]))
        # (distance to the edge, the edge's point level with the part, yaw facing the table)
        edges = list(zip(distances, points, EDGE_YAWS))
        usual, nearer = [], []
        for distance, edge, yaw in sorted(edges, key=lambda e: quantised(e[0])):
            if distance > STATION_EDGE_REACH_M + STATION_STANDOFF_M - STATION_CLOSER_M[-1]:
                continue
            for standoff, torso_inv in self._edge_stations(edge, yaw):
                if distance <= STATION_EDGE_REACH_M + STATION_STANDOFF_M - standoff:
                    (usual if standoff == STATION_STANDOFF_M else nearer).append(torso_inv)
        return [usual, nearer]

    def _under(self, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
        """The corners of the surface under (x, y): the first of ``others`` that holds it, else
        the work surface's."""
        for lower, upper in self.others:
            if lower[0] <= x <= upper[0] and lower[1] <= y <= upper[1]:
                return lower, upper
        return self.lower, self.upper

    def _edge_stations(self, edge, yaw: float) -> list[tuple[float, np.ndarray]]:
        """``(standoff, inverse torso frame)`` of every station facing ``edge`` (the edge's
        point level with a part) at ``yaw``, in :meth:`_tiers_at`'s order: laterals, torso
        heights, standoffs. Remembered by the edge point's floats: every grid point of a row
        along the edge has the same ones (read-only arrays: the same answer as a fresh build)."""
        key = (float(edge[0]), float(edge[1]), float(yaw))
        found = self._edge_cache.get(key)
        if found is None:
            found = self._edge_cache[key] = []
            facing = np.array([np.cos(yaw), np.sin(yaw)])
            for lateral in STATION_LATERALS_M:
                at_edge = np.asarray(edge) + lateral * np.array([-facing[1], facing[0]])
                for k, lift in enumerate(self._lifts):
                    for standoff in self._standoffs(at_edge, facing, yaw, k):
                        xy = at_edge - standoff * facing
                        found.append((standoff, invert(planar_pose(xy[0], xy[1], yaw) @ lift)))
        return found

    def _standoffs(self, at_edge: np.ndarray, facing: np.ndarray, yaw: float, k: int) -> list[float]:
        """The scene's standoff and the nearest clear one of :data:`STATION_CLOSER_M` (torso
        height ``k``) whose base stays inside the room."""
        usual, nearer = [], []
        (x0, y0), (x1, y1) = self.room[0].tolist(), self.room[1].tolist()
        for standoff in (STATION_STANDOFF_M, *STATION_CLOSER_M):
            xy = at_edge - standoff * facing
            x, y = xy.tolist()
            if not (x0 <= x <= x1 and y0 <= y <= y1):  # floats: np.all on a pair cost more
                continue
            if standoff == STATION_STANDOFF_M:
                usual = [standoff]
            elif self.obstacles is not None and self._stands(xy, yaw, k):
                nearer = [standoff]  # the nearest to the table that stands clear
        return usual + nearer

    def _stands(self, xy: np.ndarray, yaw: float, k: int) -> bool:
        """The padded body at torso height ``k`` misses the obstacles (judged at the base
        position rounded to 1 mm, remembered: the answer depends on the cell alone)."""
        x, y = (round(float(v), 3) for v in xy)
        key = (x, y, quantised(yaw), k)
        if key not in self._stood:
            body = self._bodies[k].set_pose(planar_pose(x, y, yaw))
            self._stood[key] = not body.collides(self.obstacles)
        return self._stood[key]
