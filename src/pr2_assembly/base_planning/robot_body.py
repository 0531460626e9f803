"""The PR2 as a rigid planar body for base placement and driving: footprint, torso, arms, held part.

While the base stands or drives, the arms hold still (the arm plan of every station starts and
ends with them at HOME; a pick, drive, place drive holds the part with the picking arm where the
pick left it), so the robot is one rigid body in ``base_footprint``: the base box of
:mod:`pr2_assembly.robot.base` (bottom on the floor), the torso box of the URDF at the torso
height, the simulator's arm primitives at their configuration, and a held part's mesh pieces.
FCL checks it against the obstacles and the resting parts; :meth:`RobotBody.clearance` is the
smallest distance to any of them. Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

from functools import lru_cache

import fcl
import numpy as np

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.frames import ARMS
from pr2_assembly.robot import base, robot_model
from pr2_assembly.robot.arm_collision import arm_links, link_shapes
from pr2_assembly.robot.base import torso_in_footprint
from pr2_assembly.robot.kinematics import ArmKinematics


def _shapes(torso_height: float, padding_m: float, arms=None, held=None) -> list[tuple[object, np.ndarray]]:
    """(FCL geometry, pose in base_footprint) of every piece of the body (see :class:`RobotBody`)."""
    sx, sy, sz = base.BASE_SIZE_M
    # grown sideways only, 1 mm off the floor: standing on the floor is not a collision
    shapes = [(fcl.Box(sx + 2 * padding_m, sy + 2 * padding_m, sz - 1e-3), _lift(sz / 2 + 5e-4))]
    torso = torso_in_footprint(torso_height)
    shapes += [(s.geometry, torso @ s.offset) for s in link_shapes("torso_lift_link", padding_m)]
    for side in ARMS:
        q, gap = (arms or {}).get(side, (robot_model.home(side), 0.0))
        links = _kinematics(side).link_poses(np.asarray(q, dtype=float), gap)
        for shape in (s for link in arm_links(side) for s in link_shapes(link, padding_m)):
            shapes.append((shape.geometry, torso @ links[shape.link] @ shape.offset))
    if held is not None:
        mesh, in_footprint = held
        body = CollisionBody(mesh, padding=padding_m)
        shapes += [(g, in_footprint @ p.pose) for g, p in zip(body.geometries, body.pieces)]
    return shapes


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
        self._offsets = [offset for _, offset in shapes]
        self.objects = [fcl.CollisionObject(g, fcl.Transform()) for g, _ in shapes]
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self.objects)
        self.manager.setup()

    def set_pose(self, pose: np.ndarray) -> RobotBody:
        """Place base_footprint at ``pose`` (4, 4); returns self."""
        for obj, offset in zip(self.objects, self._offsets):
            frame = pose @ offset
            obj.setTransform(fcl.Transform(frame[:3, :3], frame[:3, 3]))
        self.manager.update()
        return self

    def collides(self, world: CollisionWorld) -> bool:
        """True when the body touches a body of ``world``."""
        data = fcl.CollisionData(fcl.CollisionRequest(), fcl.CollisionResult())
        world.manager.collide(self.manager, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def clearance(self, world: CollisionWorld) -> float:
        """Smallest distance (m) from the body to ``world`` (0 or less when touching)."""
        data = fcl.DistanceData()
        world.manager.distance(self.manager, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)
