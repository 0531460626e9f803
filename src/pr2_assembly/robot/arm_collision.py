"""FCL collision checks of the PR2 arms: the real PR2 meshes and the simulator's primitives, padded.

Every arm link is checked twice: as the PR2's own collision mesh (pr2_description, the ``_L``
variants where it uses them; :mod:`link_meshes`), an FCL BVH model, and as the URDF collision
primitives the simulator builds its ODE geoms from (:func:`robot_model.collision_primitives`:
cylinders for the arm links, boxes for the palm and the fingers, posed at the commanded finger
gap). The primitives are fitted to the meshes but not contained in them (and a BVH cannot be
padded), so the mesh alone would accept configurations in which the simulated arm collides;
the union keeps the planner conservative towards the simulator (whatever touches the simulated
arm touches the planner's arm first) and catches what the real arm would hit beyond the
primitives (the fingers' outer bows, the clevis corners). The approach check of grasp proposals
(:func:`gripper_shapes_in_tool`) uses the primitives only: it is tuned to the ODE fingers.
Against the world (obstacles, resting parts, the carried part) the primitives are grown by
:data:`ARM_PADDING_M` (arm links) or :data:`GRIPPER_PADDING_M` (palm and fingers, which must
pass 1 cm from the part they grasp), the margin for tracking error and for the joint-space
interpolation between checked configurations. The simulator never collides robot links with
each other or with the base, so self-collisions (arm-arm, arm-torso) use the unpadded
primitives only (fitted to the meshes): they keep plans physically sensible without
over-constraining them, at half the cost of adding the meshes there too.
The torso and base are their (mesh-fitted) primitives. Expected contacts are ignored: the
fingers with the part being grasped or carried, the shoulder with the torso it is mounted on,
and the carried part with the scene (the object planner checked the part path, with its own
contact tolerance).
The shapes and paddings themselves are in :mod:`.link_shapes`.
Poses are 4x4 arrays in the world frame; units m and rad.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import fcl
import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.interrupts import c_callback_call
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.kinematic_tree import origin_matrix
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.link_shapes import (
    ARM_PADDING_M,
    BODY_LINKS,
    BODY_PADDING_M,
    FINGER_SUFFIXES,
    GRIPPER_PADDING_M,
    GRIPPER_SUFFIXES,
    MAX_CONTACTS,
    MOUNT_SUFFIXES,
    LinkShape,
    arm_links,
    arm_shapes,
    gripper_links_in_tool,
    gripper_shapes_in_tool,
    link_shapes,
)

__all__ = [  # the link shapes are re-exported: the stages import them from here
    "ARM_PADDING_M",
    "GRIPPER_PADDING_M",
    "GRIPPER_SUFFIXES",
    "ArmCollisionChecker",
    "CarriedPart",
    "arm_links",
    "arm_shapes",
    "gripper_links_in_tool",
    "gripper_shapes_in_tool",
    "link_shapes",
]

_LOG = logging.getLogger(__name__)


def _fcl_transform(pose: np.ndarray) -> fcl.Transform:
    return fcl.Transform(pose[:3, :3], pose[:3, 3])


def _manager(objects) -> fcl.DynamicAABBTreeCollisionManager:
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(list(objects))
    manager.setup()
    return manager


def _contacts(manager_a, manager_b) -> list[tuple[object, object]]:
    request = fcl.CollisionRequest(num_max_contacts=MAX_CONTACTS, enable_contact=True)
    data = fcl.CollisionData(request, fcl.CollisionResult())
    c_callback_call(manager_a.collide, manager_b, data, fcl.defaultCollisionCallback)
    return [(c.o1, c.o2) for c in data.result.contacts]


@dataclass(frozen=True, eq=False)
class CarriedPart:
    """A part held by the gripper(s) of ``holders`` at world ``pose`` (4x4)."""

    name: str
    pose: np.ndarray
    holders: tuple[str, ...]


class _ShapeSet:
    """FCL objects of some link shapes, with a broad-phase manager."""

    def __init__(self, shapes: list[LinkShape]):
        self.shapes = shapes
        self.objects = [fcl.CollisionObject(s.geometry, fcl.Transform()) for s in shapes]
        self.manager = _manager(self.objects)
        # the same objects but the fingers: a holding gripper's fingers always touch its part,
        # and their up to MAX_CONTACTS expected contacts a check cost most of a carry's checks
        fingerless = [o for o, s in zip(self.objects, shapes) if not s.link.endswith(FINGER_SUFFIXES)]
        self.without_fingers = _manager(fingerless)
        self.links = sorted({s.link for s in shapes})
        index = {link: k for k, link in enumerate(self.links)}
        self.link_index = np.array([index[s.link] for s in shapes], dtype=int)
        self.offsets = np.stack([s.offset for s in shapes]) if shapes else np.zeros((0, 4, 4))

    def place(self, frame: np.ndarray, link_poses: dict) -> None:
        # one batched product for all shapes: the per-shape 4x4 products were a fifth of a check
        links = np.stack([link_poses[link] for link in self.links])
        poses = frame @ links[self.link_index] @ self.offsets
        for obj, pose in zip(self.objects, poses):  # a third faster than building fcl.Transform
            obj.setRotation(pose[:3, :3])
            obj.setTranslation(pose[:3, 3])
        self.manager.update()
        self.without_fingers.update()


class _ArmObjects:
    """The FCL objects of one arm, posed from a joint configuration: the padded set (against the
    world) and the simulator's primitives (against the robot itself)."""

    def __init__(self, side: str, torso_pose: np.ndarray):
        self.side = side
        self.kin = ArmKinematics(side)
        self.torso_pose = torso_pose
        self.padded = _ShapeSet(arm_shapes(side, padded=True))
        self.nominal = _ShapeSet(arm_shapes(side, padded=False, meshes=False))
        self.placed: tuple | None = None

    @property
    def shapes(self) -> list[LinkShape]:
        return self.padded.shapes + self.nominal.shapes

    def place(self, q, gap: float) -> None:
        key = (tuple(np.round(np.asarray(q, dtype=float), 12)), round(float(gap), 6))
        if key == self.placed:
            return
        poses = self.kin.link_poses(q, gap)
        self.padded.place(self.torso_pose, poses)
        self.nominal.place(self.torso_pose, poses)
        self.placed = key


class ArmCollisionChecker:
    """Checks arm configurations against the scene, the robot body, the other arm and a held part.

    Parameters
    ----------
    obstacles : sequence of (name, trimesh.Trimesh, (4, 4) pose)
        Static obstacles, world frame.
    parts : sequence of (name, trimesh.Trimesh, (4, 4) pose)
        Parts at rest (their current poses); update with :meth:`set_part_pose`.
    torso_pose, base_pose : (4, 4) ndarray
        torso_lift_link and base_footprint in the world.
    padding : float
        Clearance (m) added to the box pieces of obstacles and resting parts (on top of the
        arm's own padding).
    """

    @classmethod
    def for_task(cls, task) -> ArmCollisionChecker:
        """The checker of a task's scene: its obstacles, every part at its initial pose, its robot."""
        from pr2_assembly.robot.gripper import torso_pose

        obstacles = [(o.name, o.mesh, o.pose) for o in task.obstacles]
        parts = [(p.name, p.mesh, p.initial) for p in task.parts]
        return cls(obstacles, parts, torso_pose(task), task.robot.base_pose)

    def __init__(self, obstacles, parts, torso_pose, base_pose, padding: float = 0.0):
        self.world = CollisionWorld()
        for name, mesh, pose in list(obstacles) + list(parts):
            self.world.add(name, mesh, pose, padding)
        self._meshes = {name: mesh for name, mesh, _ in parts}
        self._carried_bodies: dict[str, CollisionBody] = {}
        self._scene_managers: dict[frozenset, object] = {}
        self.arms = {side: _ArmObjects(side, torso_pose) for side in ARMS}
        self.static: dict[str, tuple[np.ndarray, float]] = {}
        self._label: dict[int, tuple[str, str]] = {}
        for side, arm in self.arms.items():
            self._label.update({id(s.geometry): (side, s.link) for s in arm.shapes})
        self._body = self._body_manager(torso_pose, base_pose, 0.0)
        self._padded_body = self._body_manager(torso_pose, base_pose, BODY_PADDING_M)
        for name in self.world.names:
            self._label.update({id(g): ("scene", name) for g in self.world.body(name).geometries})

    def _body_manager(self, torso_pose, base_pose, padding: float):
        base_link = base_pose @ origin_matrix(
            robot_model.robot_urdf().joint_map["base_footprint_joint"].origin
        )
        objects = []
        for link, frame in zip(BODY_LINKS, (torso_pose, base_link)):
            for shape in link_shapes(link, padding):
                self._label[id(shape.geometry)] = ("body", link)
                objects.append(fcl.CollisionObject(shape.geometry, _fcl_transform(frame @ shape.offset)))
        return _manager(objects)

    def move_robot(self, torso_pose: np.ndarray, base_pose: np.ndarray) -> None:
        """Stand the robot elsewhere (torso_lift_link and base_footprint, (4, 4) world), the
        scene's bodies kept: a base planner's candidate stations share one scene and its BVHs."""
        self._label = {key: label for key, label in self._label.items() if label[0] != "body"}
        for arm in self.arms.values():
            arm.torso_pose, arm.placed = torso_pose, None
        self._body = self._body_manager(torso_pose, base_pose, 0.0)
        self._padded_body = self._body_manager(torso_pose, base_pose, BODY_PADDING_M)

    def part_pose(self, name: str) -> np.ndarray:
        """Where resting part ``name`` is (4, 4)."""
        return self.world.body(name).pose

    def set_part_pose(self, name: str, pose: np.ndarray) -> None:
        """Move resting part ``name`` (e.g. to its target after its step)."""
        self.world.set_pose(name, pose)
        self._scene_managers.clear()

    def set_static_arm(self, side: str, q, gap: float = 0.0) -> None:
        """Configuration (7,) and finger gap (m) of an arm that is not moving."""
        self.static[side] = (np.asarray(q, dtype=float).copy(), float(gap))

    def _scene(self, excluded: frozenset):
        if excluded not in self._scene_managers:
            objects = [o for n in self.world.names if n not in excluded for o in self.world.body(n).objects]
            self._scene_managers[excluded] = _manager(objects)
        return self._scene_managers[excluded]

    def _carried(self, carried: CarriedPart):
        if carried.name not in self._carried_bodies:
            body = CollisionBody(self._meshes[carried.name])
            self._label.update({id(g): ("carried", carried.name) for g in body.geometries})
            self._carried_bodies[carried.name] = body
        body = self._carried_bodies[carried.name]
        body.set_pose(carried.pose)
        return body.manager

    def check(self, moving: dict, carried: CarriedPart | None = None, touching: str | None = None) -> str:
        """First unexpected contact, as text (``""`` when the configuration is collision-free).

        Parameters
        ----------
        moving : dict of str -> ((7,) array_like, float)
            Side -> (arm configuration rad, finger gap m) of each arm that moves.
        carried : CarriedPart, optional
            The part held by the moving gripper(s); it leaves the scene while carried.
        touching : str, optional
            A resting part the fingers may touch (the part being grasped or released).
        """
        work_clock.tick(work_clock.ARM_CHECK_UNITS)  # the planners' clock counts work, not wall time
        for side, (q, gap) in moving.items():
            self.arms[side].place(q, gap)
        for side, (q, gap) in self.static.items():
            if side not in moving:
                self.arms[side].place(q, gap)
        pairs = self._candidate_pairs(moving, carried)
        holders = carried.holders if carried is not None else ()
        for o1, o2 in pairs:
            reason = self._unexpected(self._label.get(id(o1)), self._label.get(id(o2)), touching, holders)
            if reason:
                return reason
        return ""

    def _candidate_pairs(self, moving: dict, carried: CarriedPart | None):
        excluded = frozenset([carried.name]) if carried is not None else frozenset()
        scene = self._scene(excluded)
        sides = list(moving)
        others = [s for s in self.static if s not in moving]
        pairs = []
        for side in sides:
            arm = self.arms[side]
            pairs += _contacts(scene, arm.padded.manager) + _contacts(self._body, arm.nominal.manager)
            pairs += [p for o in others for p in _contacts(self.arms[o].nominal.manager, arm.nominal.manager)]
        if len(sides) == 2:
            pairs += _contacts(self.arms[sides[0]].nominal.manager, self.arms[sides[1]].nominal.manager)
        if carried is not None:
            part = self._carried(carried)
            pairs += _contacts(self._padded_body, part)
            for side in sides + others:
                pairs += _contacts(self._against_held(side, carried), part)
        return pairs

    def _against_held(self, side: str, carried: CarriedPart):
        """The padded shapes of arm ``side`` that may not touch ``carried``: a holder's fingers
        do (``_unexpected`` allows them), so they are left out of its query."""
        padded = self.arms[side].padded
        return padded.without_fingers if side in carried.holders else padded.manager

    @staticmethod
    def _unexpected(label_a, label_b, touching, holders) -> str:
        """Text for a contact that counts as a collision, ``""`` for an expected one."""
        if label_a is None or label_b is None:
            return ""
        for first, second in ((label_a, label_b), (label_b, label_a)):
            kind, name = first
            allowed = second == ("scene", touching) or (second[0] == "carried" and kind in holders)
            if kind in ARMS and name.endswith(FINGER_SUFFIXES) and allowed:
                return ""
            if kind == "body" and second[0] in ARMS and second[1].endswith(MOUNT_SUFFIXES):
                return ""
        return f"{label_a[1]} hits {label_b[1]}"
