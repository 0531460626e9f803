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
Poses are 4x4 arrays in the world frame; units m and rad.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import fcl
import numpy as np
import trimesh

from pr2_assembly.model.collision import CollisionBody, CollisionWorld
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.interrupts import c_callback_call
from pr2_assembly.robot import link_meshes, robot_model
from pr2_assembly.robot.kinematic_tree import origin_matrix
from pr2_assembly.robot.kinematics import ArmKinematics

_LOG = logging.getLogger(__name__)

ARM_PADDING_M = 0.01
"""Growth of the arm-link primitives (shoulder to wrist) against the world."""
GRIPPER_PADDING_M = 0.005
"""Growth of the palm and finger primitives against the world. Tracking error at the tool is
about 1 mm (sim_robot gains); the approach opens the fingers 1 cm wider than the part on each
side (:data:`gripper.APPROACH_CLEARANCE_M`), so the margin must stay below that."""
BODY_PADDING_M = 0.01
"""Growth of the torso and base primitives against a carried part."""
FINGER_SUFFIXES = (
    "gripper_l_finger_link",
    "gripper_r_finger_link",
    "gripper_l_finger_tip_link",
    "gripper_r_finger_tip_link",
)
GRIPPER_SUFFIXES = ("gripper_palm_link", *FINGER_SUFFIXES)
MOUNT_SUFFIXES = ("shoulder_pan_link", "shoulder_lift_link")
"""Links that overlap the torso box they are mounted on: their contacts with the body are expected."""
BODY_LINKS = ("torso_lift_link", "base_link")
MAX_CONTACTS = 1000


@dataclass(frozen=True, eq=False)
class LinkShape:
    """One collision primitive: ``link`` name, FCL ``geometry``, ``offset`` (4x4) in the link frame."""

    link: str
    geometry: object
    offset: np.ndarray


def fcl_geometry(primitive: robot_model.CollisionPrimitive):
    """The FCL box, cylinder or sphere of a URDF collision primitive."""
    if primitive.kind == "box":
        return fcl.Box(*primitive.size)
    if primitive.kind == "cylinder":
        return fcl.Cylinder(*primitive.size)
    return fcl.Sphere(primitive.size[0])


def padding_of(link: str) -> float:
    """World padding (m) of a link's primitives: gripper links get the smaller margin."""
    return GRIPPER_PADDING_M if link.endswith(GRIPPER_SUFFIXES) else ARM_PADDING_M


def link_shapes(link: str, padding: float = 0.0) -> list[LinkShape]:
    """Fresh FCL shapes of one link's URDF collision primitives, grown by ``padding`` (m)."""
    primitives = robot_model.collision_primitives(link)
    return [LinkShape(link, fcl_geometry(p.padded(padding)), p.origin) for p in primitives]


@lru_cache(maxsize=2)
def arm_links(side: str) -> tuple[str, ...]:
    """Links of one arm (shoulder pan to finger tips) that have collision primitives."""
    names = ArmKinematics(side).link_poses(np.zeros(7)).keys()
    return tuple(n for n in names if robot_model.collision_primitives(n))


@lru_cache(maxsize=64)
def mesh_outside(link: str, padding: float) -> bool:
    """True if the link's PR2 collision mesh reaches outside its primitives grown by ``padding``.

    Judged on the mesh's vertices and 4,000 seeded surface samples (a triangle whose corners lie
    in one convex primitive lies in it). A mesh inside its primitives adds nothing to a check
    against them, so :func:`mesh_shape` leaves it out (the forearm and wrist links, padded).
    """
    found = link_meshes.collision_mesh(link)
    if found is None:
        return False
    mesh, offset = found
    samples, _ = trimesh.sample.sample_surface(mesh, 4000, seed=0)
    points = np.vstack([mesh.vertices, samples]) @ offset[:3, :3].T + offset[:3, 3]
    depth = np.max([p.padded(padding).depth(points) for p in robot_model.collision_primitives(link)], axis=0)
    return bool(np.any(depth < 0.0))


def mesh_shape(link: str, padding: float = 0.0) -> list[LinkShape]:
    """The FCL BVH model of an arm link's PR2 collision mesh; empty if it has none or if it
    lies inside the link's primitives grown by ``padding`` (:func:`mesh_outside`).

    Built once per link and shared (read-only: FCL objects only point at their geometry); the
    per-candidate scenes of base placement spent a third of their set-up building them."""
    return list(_mesh_shape(link, round(float(padding), 9)))


@lru_cache(maxsize=64)
def _mesh_shape(link: str, padding: float) -> tuple[LinkShape, ...]:
    found = link_meshes.collision_mesh(link)
    if found is None or not mesh_outside(link, padding):
        return ()
    mesh, offset = found
    model = fcl.BVHModel()
    model.beginModel(len(mesh.vertices), len(mesh.faces))
    model.addSubModel(np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces))
    model.endModel()
    offset = np.array(offset, dtype=float)
    offset.flags.writeable = False
    return (LinkShape(link, model, offset),)


def arm_shapes(side: str, padded: bool = True, meshes: bool = True) -> list[LinkShape]:
    """Shapes of one arm: fresh primitives (``padded``: grown by :func:`padding_of`, the world
    set) and, with ``meshes``, the (shared) PR2 collision meshes that reach outside them."""
    pad = {n: padding_of(n) if padded else 0.0 for n in arm_links(side)}
    shapes = [s for n in arm_links(side) for s in link_shapes(n, pad[n])]
    return shapes + ([s for n in arm_links(side) for s in mesh_shape(n, pad[n])] if meshes else [])


@lru_cache(maxsize=32)
def _tool_from_links(gap: float) -> dict[str, np.ndarray]:
    kin = ArmKinematics("right")
    poses = kin.link_poses(np.zeros(7), gap)
    tool_inv = np.linalg.inv(poses[kin.tool_link])
    return {link: tool_inv @ pose for link, pose in poses.items()}


def gripper_links_in_tool(gap: float) -> dict[str, np.ndarray]:
    """Right-arm link poses (4x4) in ``r_gripper_tool_frame`` at finger opening ``gap`` (m)."""
    return _tool_from_links(round(float(gap), 4))


def gripper_shapes_in_tool(
    gap: float, padded: bool = True, meshes: bool = False
) -> list[tuple[object, np.ndarray]]:
    """The right gripper's palm, finger and wrist primitives posed in its tool frame.

    Parameters
    ----------
    gap : float
        Finger opening (m).
    padded : bool
        Grown by the world padding (what the planner checks), else the simulator's primitives.
    meshes : bool
        Also the PR2 collision meshes that reach outside them (the planners' whole model).

    Returns
    -------
    list of (fcl geometry, (4, 4) ndarray)
        Geometry and its pose in ``r_gripper_tool_frame`` (x = approach, y = closing axis).
    """
    in_tool = gripper_links_in_tool(gap)
    suffixes = (*GRIPPER_SUFFIXES, "wrist_roll_link", "wrist_flex_link")
    shapes = [s for s in arm_shapes("right", padded, meshes) if s.link.endswith(suffixes)]
    return [(s.geometry, in_tool[s.link] @ s.offset) for s in shapes]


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
            pairs += [p for side in sides + others for p in _contacts(self.arms[side].padded.manager, part)]
        return pairs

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
