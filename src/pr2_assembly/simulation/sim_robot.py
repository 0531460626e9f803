"""The PR2 in ODE, built from the package URDF: a kinematic base and torso, two dynamic 7-DOF arms.

Base and torso are kinematic bodies (:mod:`sim_base`) the shoulders hang from. Each of the 14
arm joints is an ODE hinge whose child link is one body; links behind fixed joints
(upper_arm_link, forearm_link, palm, tool frame) are merged into their parent's body, and the
fingers are kinematic geoms on the wrist-roll body whose offsets follow the gripper gap (their
mass is merged at the closed pose). The base and torso geoms ride on the kinematic mount.

Joint drive (like Gazebo's PR2 position controllers, torque = p (q_des - q) + d (qd_des - qd)):
an ODE joint motor with target speed ``v = qd_ff + (p/d) (q_des - q)``, force limit = URDF effort
and motor CFM = 1/d, so ODE applies ``d (v - qd)`` implicitly (stable at any gain). The arm links
have gravity off: the real PR2 arms are spring-counterbalanced, and the 30 N m motors could not
hold a 15 kg arm against gravity otherwise. Payload weight still loads the motors.
Units: m, rad, kg, s; poses are 4x4 world arrays.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import ode

from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.kinematic_tree import ArmTree, origin_matrix
from pr2_assembly.simulation import sim_base

_LOG = logging.getLogger(__name__)

# Collision categories (ODE category/collide bits): robot-robot pairs are never tested.
# A pair is tested if (cat1 & collide2) or (cat2 & collide1). Sleeping parts are tested only
# against arms and awake parts (which wake them).
CAT_STATIC, CAT_PART, CAT_ARM, CAT_ROBOT_STATIC, CAT_SLEEPING = 1, 2, 4, 8, 16
COLLIDE_BITS = {
    CAT_STATIC: CAT_PART | CAT_ARM,
    CAT_PART: CAT_STATIC | CAT_PART | CAT_ARM | CAT_ROBOT_STATIC,
    CAT_ARM: CAT_STATIC | CAT_PART,
    CAT_ROBOT_STATIC: CAT_PART,
    CAT_SLEEPING: CAT_ARM | CAT_PART,
}
TORSO_JOINT = "torso_lift_joint"

# Arm position-controller gains: joint suffix -> (p in N m/rad, d in N m s/rad). Gazebo's PR2 arm
# controllers (pr2_controller_configuration_gazebo, pr2_arm_controllers.yaml) use p = 2400, 1200,
# 1000, 700, 300, 300, 300 with d = 18, 10, 6, 4, 6, 4, 4 plus integral terms. Without the integral
# term the tracking error under acceleration is about I qdd / p (2 mrad, 1.6 mm at the tool), more
# than the 0.5 mm clearance of a leg in its hole, so p here is 5x Gazebo's and d = p / 100 s
# (position loop 100 /s, well damped; the implicit motor damping keeps it stable).
ARM_GAINS = (
    ("shoulder_pan_joint", 12000.0, 120.0),
    ("shoulder_lift_joint", 6000.0, 60.0),
    ("upper_arm_roll_joint", 5000.0, 50.0),
    ("elbow_flex_joint", 3500.0, 35.0),
    ("forearm_roll_joint", 1500.0, 15.0),
    ("wrist_flex_joint", 1500.0, 15.0),
    ("wrist_roll_joint", 1500.0, 15.0),
)


def ode_param_ids() -> dict[str, int]:
    """Joint parameter ids of the linked ODE library.

    Debian's PyODE exports the pre-0.13 numbering (``ode.ParamFMax == 3``) while ODE 0.16 inserted
    ``dParamLoVel``/``dParamHiVel`` after ``dParamVel``; probing the defaults (fudge factor 1.0)
    tells which layout the library really uses.
    """
    world = ode.World()
    body = ode.Body(world)
    hinge = ode.HingeJoint(world)
    hinge.attach(body, ode.environment)
    if hinge.getParam(6) == 1.0:  # ODE >= 0.13: LoStop HiStop Vel LoVel HiVel FMax Fudge Bounce CFM
        return {"lo": 0, "hi": 1, "vel": 2, "fmax": 5, "cfm": 8, "stop_erp": 9, "stop_cfm": 10}
    return {"lo": 0, "hi": 1, "vel": 2, "fmax": 3, "cfm": 6, "stop_erp": 7, "stop_cfm": 8}


PARAM = ode_param_ids()


# ----------------------------------------------------------------------------- rigid-body helpers
def rigid_mass(items) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, centre of mass (3,) and inertia (3, 3) about it, all in one frame.

    Parameters
    ----------
    items : iterable of (mass kg, com (3,), inertia (3, 3) about com, in the common frame)
    """
    items = [(m, np.asarray(c, float), np.asarray(i, float)) for m, c, i in items if m > 0.0]
    total = sum(m for m, _c, _i in items)
    com = sum(m * c for m, c, _i in items) / total
    inertia = np.zeros((3, 3))
    for m, c, i in items:
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return total, com, inertia


def box_inertia(mass: float, extents) -> np.ndarray:
    """Inertia (3, 3) of a solid box about its centre, box axes."""
    x, y, z = np.asarray(extents, float) ** 2
    return mass / 12.0 * np.diag([y + z, x + z, x + y])


def ode_mass(mass: float, inertia: np.ndarray) -> ode.Mass:
    """An ``ode.Mass`` with the centre of mass at the body origin."""
    out = ode.Mass()
    i = inertia
    out.setParameters(mass, 0.0, 0.0, 0.0, i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])
    return out


def set_body_pose(body: ode.Body, pose: np.ndarray) -> None:
    """Place a body (4x4 world pose of its frame) and zero its velocity."""
    body.setPosition(pose[:3, 3].tolist())
    body.setRotation(pose[:3, :3].reshape(9).tolist())
    body.setLinearVel((0.0, 0.0, 0.0))
    body.setAngularVel((0.0, 0.0, 0.0))


def body_pose(body: ode.Body) -> np.ndarray:
    """4x4 world pose of a body frame."""
    pose = np.eye(4)
    pose[:3, :3] = np.reshape(body.getRotation(), (3, 3))
    pose[:3, 3] = body.getPosition()
    return pose


def place_geom_offset(geom, offset: np.ndarray) -> None:
    """Set a body geom's offset (4x4 in the body frame)."""
    geom.setOffsetPosition(offset[:3, 3].tolist())
    geom.setOffsetRotation(offset[:3, :3].reshape(9).tolist())


def make_geom(space, primitive: robot_model.CollisionPrimitive, category: int):
    """An ODE geom for a URDF collision primitive (box / cylinder / sphere)."""
    if primitive.kind == "box":
        geom = ode.GeomBox(space, primitive.size)
    elif primitive.kind == "cylinder":
        geom = ode.GeomCylinder(space, *primitive.size)
    else:
        geom = ode.GeomSphere(space, primitive.size[0])
    geom.setCategoryBits(category)
    geom.setCollideBits(COLLIDE_BITS[category])
    return geom


def link_inertial(link) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com (3,), inertia (3, 3)) of a URDF link in its own frame; zero mass if none."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    frame = origin_matrix(inertial.origin)
    i = inertial.inertia
    tensor = np.array([[i.ixx, i.ixy, i.ixz], [i.ixy, i.iyy, i.iyz], [i.ixz, i.iyz, i.izz]])
    rot = frame[:3, :3]
    return float(inertial.mass), frame[:3, 3], rot @ tensor @ rot.T


# ----------------------------------------------------------------------------- one arm
@dataclass(eq=False)
class ArmBody:
    """One ODE body: movable ``link``, frame = link frame shifted to the centre of mass ``com``."""

    link: str
    body: ode.Body
    com: np.ndarray
    members: list[str] = field(default_factory=list)
    geoms: list = field(default_factory=list)

    def link_pose(self) -> np.ndarray:
        """World pose (4x4) of the movable link frame."""
        pose = body_pose(self.body)
        pose[:3, 3] -= pose[:3, :3] @ self.com
        return pose


class SimArm:
    """Bodies, hinges and kinematic fingers of one arm (``side`` "right"/"left").

    The arm is built at q = 0 (the ODE hinge zero) in the torso frame ``torso`` (4x4 world).
    """

    def __init__(self, world, space, robot, side: str, torso: np.ndarray, mount=ode.environment):
        self.side = side
        self.prefix = robot_model.side_prefix(side)
        self.joint_names = robot_model.arm_joint_names(side)
        self.tree = ArmTree.from_urdf(robot, "torso_lift_link", self.prefix)
        self.tool_link = f"{self.prefix}_gripper_tool_frame"
        self._robot = robot
        self._torso = torso
        self._mount = mount
        self._owner = self._owners()
        self.gap = 0.0
        poses = self.tree_poses(np.zeros(7), 0.0)
        self.bodies = [self._make_body(world, space, joint, poses) for joint in self.joint_names]
        self.hinges = [self._make_hinge(world, k, poses) for k in range(7)]
        self.gripper = self.bodies[-1]
        self._finger_geoms = [g for g in self.gripper.geoms if g.link not in self._fixed_members]

    # ------------------------------------------------------------------ tree bookkeeping
    def _owners(self) -> dict[str, str]:
        """Link -> movable link whose body carries it (fixed joints and fingers merged)."""
        owner = {}
        movable_children = {j.child: j for j in self.tree.joints if j.name in self.joint_names}
        for joint in self.tree.joints:  # parent-first order
            owner[joint.child] = joint.child if joint.child in movable_children else owner[joint.parent]
        self._fixed_members = {
            j.child for j in self.tree.joints if j.kind == "fixed" or j.child in movable_children
        }
        return owner

    def tree_poses(self, q, gap: float) -> dict[str, np.ndarray]:
        """World poses (4x4) of every arm link for joint values ``q`` (7,) and finger ``gap`` (m)."""
        values = dict(zip(self.joint_names, np.asarray(q, float).tolist()))
        values.update(self.tree.finger_values(gap))
        return {name: self._torso @ pose for name, pose in self.tree.link_poses(values).items()}

    def _make_body(self, world, space, joint_name: str, poses) -> ArmBody:
        link = self._robot.joint_map[joint_name].child
        members = [name for name, owner in self._owner.items() if owner == link]
        inv = invert(poses[link])
        items = []
        for name in members:
            rel = inv @ poses[name]
            mass, com, inertia = link_inertial(self._robot.link_map[name])
            items.append((mass, rel[:3, :3] @ com + rel[:3, 3], rel[:3, :3] @ inertia @ rel[:3, :3].T))
        mass, com, inertia = rigid_mass(items)
        body = ode.Body(world)
        body.setMass(ode_mass(mass, inertia))
        body.setGravityMode(False)  # counterbalanced arm (module docstring)
        arm_body = ArmBody(link, body, com, members)
        frame = poses[link].copy()
        frame[:3, 3] += frame[:3, :3] @ com
        set_body_pose(body, frame)
        for name in members:
            self._add_link_geoms(space, arm_body, name, invert(frame) @ poses[name])
        return arm_body

    def _add_link_geoms(self, space, arm_body: ArmBody, name: str, link_in_body: np.ndarray) -> None:
        for primitive in robot_model.collision_primitives(name):
            geom = make_geom(space, primitive, CAT_ARM)
            geom.setBody(arm_body.body)
            geom.link, geom.origin, geom.side = name, primitive.origin, self.side
            geom.primitive = primitive  # for the exact-surface check (sim_contacts.link_play)
            place_geom_offset(geom, link_in_body @ geom.origin)
            arm_body.geoms.append(geom)

    def _make_hinge(self, world, k: int, poses) -> ode.HingeJoint:
        joint = self._robot.joint_map[self.joint_names[k]]
        parent = self._mount if k == 0 else self.bodies[k - 1].body
        hinge = ode.HingeJoint(world)
        hinge.attach(self.bodies[k].body, parent)
        frame = poses[joint.child]  # at q = 0 the child frame is the joint frame
        hinge.setAnchor(frame[:3, 3].tolist())
        hinge.setAxis((frame[:3, :3] @ np.asarray(joint.axis, float)).tolist())
        hard = robot_model.hard_joint_limits(joint.name)
        if not hard.continuous and -math.pi < hard.lower and hard.upper < math.pi:
            hinge.setParam(PARAM["lo"], hard.lower)  # ODE stops must lie in (-pi, pi)
            hinge.setParam(PARAM["hi"], hard.upper)
        hinge.setParam(PARAM["fmax"], float(hard.effort))
        return hinge

    # ------------------------------------------------------------------ state
    def teleport(self, q, gap: float | None = None) -> None:
        """Place every body at joint values ``q`` (7,) with zero velocity."""
        if gap is not None:
            self.set_gap(gap)
        poses = self.tree_poses(q, 0.0)
        for arm_body in self.bodies:
            frame = poses[arm_body.link].copy()
            frame[:3, 3] += frame[:3, :3] @ arm_body.com
            set_body_pose(arm_body.body, frame)
            arm_body.body.enable()

    def set_gap(self, gap: float) -> None:
        """Move the kinematic finger geoms to a finger opening ``gap`` (m)."""
        self.gap = float(gap)
        link = self.gripper.link
        poses = self.tree.link_poses({**self.tree.finger_values(self.gap)})
        inv = invert(poses[link])
        shift = np.eye(4)
        shift[:3, 3] = -self.gripper.com
        for geom in self._finger_geoms:
            place_geom_offset(geom, shift @ inv @ poses[geom.link] @ geom.origin)

    def member_in_gripper(self, link: str, gap: float | None = None) -> np.ndarray:
        """Pose (4x4) of a gripper-body member link in the wrist-roll link frame."""
        poses = self.tree.link_poses(self.tree.finger_values(self.gap if gap is None else gap))
        return invert(poses[self.gripper.link]) @ poses[link]

    def link_poses(self) -> dict[str, np.ndarray]:
        """World poses (4x4) of every arm link from the body states."""
        rel = self.tree.link_poses(self.tree.finger_values(self.gap))
        out = {}
        for arm_body in self.bodies:
            pose = arm_body.link_pose()
            inv = invert(rel[arm_body.link])
            for name in arm_body.members:
                out[name] = pose @ inv @ rel[name]
        return out

    def tool_pose(self) -> np.ndarray:
        """World pose (4x4) of ``{r,l}_gripper_tool_frame``."""
        return self.gripper.link_pose() @ self.member_in_gripper(self.tool_link)


# ----------------------------------------------------------------------------- the robot
class SimRobot:
    """Both arms plus the kinematic base and torso; joint order: right arm then left arm (14,).

    Parameters
    ----------
    world, space : ode.World, ode.Space
    base_pose : (4, 4) ndarray
        base_footprint in the world.
    torso_height : float
        torso_lift_joint value (m), fixed.
    gains : tuple of (joint suffix, p, d)
        Position controller gains (see :data:`ARM_GAINS`).
    """

    def __init__(self, world, space, base_pose: np.ndarray, torso_height: float, gains=ARM_GAINS):
        robot = robot_model.robot_urdf()
        self.mount = sim_base.Mount(world, base_pose, torso_height, sim_base.base_link_origin(robot))
        self.static_geoms = self._static_geoms(space)
        torso = self.static_poses["torso_lift_link"]
        self.arms = {
            side: SimArm(world, space, robot, side, torso, self.mount.torso) for side in ("right", "left")
        }
        self.joint_names = self.arms["right"].joint_names + self.arms["left"].joint_names
        self.index = {name: k for k, name in enumerate(self.joint_names)}
        self.hinges = self.arms["right"].hinges + self.arms["left"].hinges
        table = {suffix: (p, d) for suffix, p, d in gains}
        pd = np.array([table[name.split("_", 1)[1]] for name in self.joint_names])
        self.kp = pd[:, 0] / pd[:, 1]  # 1/s: motor speed per rad of error
        for hinge, damping in zip(self.hinges, pd[:, 1]):
            hinge.setParam(PARAM["cfm"], 1.0 / damping)
        self.q = np.zeros(14)
        self.hold = np.zeros(14)
        self._vel = PARAM["vel"]

    @property
    def torso_height(self) -> float:
        """torso_lift_joint (m) as commanded."""
        return self.mount.torso_height

    @property
    def static_poses(self) -> dict[str, np.ndarray]:
        """World poses (4x4) of base_footprint, base_link and torso_lift_link (the mount)."""
        return self.mount.link_poses()

    def _static_geoms(self, space) -> list:
        geoms = []
        for name, pose in self.static_poses.items():
            body = self.mount.torso if name == "torso_lift_link" else self.mount.base
            for primitive in robot_model.collision_primitives(name):
                geom = make_geom(space, primitive, CAT_ROBOT_STATIC)
                geom.setBody(body)
                place_geom_offset(geom, self.mount.offset_in(name, pose @ primitive.origin))
                geom.link, geom.side = name, None
                geoms.append(geom)
        return geoms

    # ------------------------------------------------------------------ state
    def read(self) -> np.ndarray:
        """Measured joint positions (14,) in rad, unwrapped past +-pi against the last reading."""
        delta = np.array([h.getAngle() for h in self.hinges]) - self.q
        if np.abs(delta).max() > math.pi:
            delta = np.remainder(delta + math.pi, 2.0 * math.pi) - math.pi
        self.q = self.q + delta
        return self.q

    def velocities(self) -> np.ndarray:
        """Measured joint speeds (14,) in rad/s."""
        return np.fromiter((h.getAngleRate() for h in self.hinges), float, 14)

    def teleport(self, side: str, q) -> None:
        """Place one arm at ``q`` (7,) at rest and hold it there."""
        q = np.asarray(q, float)
        self.arms[side].teleport(q)
        offset = 0 if side == "right" else 7
        self.q[offset : offset + 7] = q
        self.hold[offset : offset + 7] = q

    def drive(self, q_des: np.ndarray, v_ff: np.ndarray) -> None:
        """Set the motor speeds for targets ``q_des`` (14,) rad and feed-forward ``v_ff`` (14,) rad/s."""
        speeds = v_ff + self.kp * (q_des - self.q)
        vel = self._vel
        for hinge, speed in zip(self.hinges, speeds.tolist()):
            hinge.setParam(vel, speed)

    def link_poses(self) -> dict[str, np.ndarray]:
        """World poses (4x4) of every robot link."""
        out = dict(self.static_poses)
        for arm in self.arms.values():
            out.update(arm.link_poses())
        return out
