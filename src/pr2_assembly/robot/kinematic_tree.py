"""One PR2 arm's kinematic tree (arm, palm, fingers) as read from a parsed URDF.

Joint origins as 4x4 matrices, forward kinematics of the tool chain and of every link of the
subtree (all links in one compiled call, :mod:`.fk_kernel`). :mod:`kinematics` builds FK/IK on
it. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.robot import fk_kernel
from pr2_assembly.robot.ik_closed_form import ArmGeometry

_EXPECTED_AXES = ("z", "y", "x", "y", "x", "y", "x")
_AXIS_NAMES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def origin_matrix(origin) -> np.ndarray:
    """4x4 transform of a URDF ``<origin>`` (xyz, rpy with R = Rz(yaw) Ry(pitch) Rx(roll))."""
    xyz = [0.0, 0.0, 0.0] if origin is None or origin.xyz is None else origin.xyz
    rpy = [0.0, 0.0, 0.0] if origin is None or origin.rpy is None else origin.rpy
    out = np.eye(4)
    out[:3, :3] = axis_rotation((0, 0, 1), rpy[2]) @ axis_rotation((0, 1, 0), rpy[1])
    out[:3, :3] = out[:3, :3] @ axis_rotation((1, 0, 0), rpy[0])
    out[:3, 3] = xyz
    return out


def axis_rotation(axis, angle: float) -> np.ndarray:
    """3x3 rotation about a unit ``axis`` (3,) by ``angle`` rad (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotation_error(rot_a: np.ndarray, rot_b: np.ndarray) -> float:
    """Angle (rad) of ``rot_a^T rot_b``, accurate near zero."""
    chord = np.linalg.norm(rot_a - rot_b) / (2.0 * np.sqrt(2.0))
    return float(2.0 * np.arcsin(min(chord, 1.0)))


@dataclass(frozen=True)
class TreeJoint:
    """One joint of the subtree. ``mimic`` is (joint, multiplier, offset) or None."""

    name: str
    parent: str
    child: str
    origin: np.ndarray
    kind: str
    axis: tuple
    mimic: tuple | None

    def motion(self, value: float) -> np.ndarray:
        """4x4 joint motion for ``value`` (rad or m). Plain floats: FK runs in the IK loop."""
        x, y, z = self.axis
        if self.kind in ("revolute", "continuous"):
            c, s = math.cos(value), math.sin(value)
            t = 1.0 - c
            return np.array(
                [
                    [c + t * x * x, t * x * y - s * z, t * x * z + s * y, 0.0],
                    [t * x * y + s * z, c + t * y * y, t * y * z - s * x, 0.0],
                    [t * x * z - s * y, t * y * z + s * x, c + t * z * z, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                ]
            )
        out = np.eye(4)
        if self.kind == "prismatic":
            out[:3, 3] = (value * x, value * y, value * z)
        return out


def _tree_joint(joint) -> TreeJoint:
    axis = tuple(float(a) for a in (joint.axis or (1.0, 0.0, 0.0)))
    mimic = None
    if joint.mimic is not None:
        mimic = (joint.mimic.joint, joint.mimic.multiplier or 1.0, joint.mimic.offset or 0.0)
    origin = origin_matrix(joint.origin)
    return TreeJoint(joint.name, joint.parent, joint.child, origin, joint.type, axis, mimic)


class ArmTree:
    """The subtree below ``{prefix}_shoulder_pan_joint``, joints in parent-first order."""

    def __init__(self, root: str, joints: list[TreeJoint], prefix: str):
        self.root = root
        self.prefix = prefix
        self.joints = joints
        self._by_child = {j.child: j for j in joints}
        self._chains: dict[str, list[TreeJoint]] = {}
        self._folded: dict[str, tuple[list, np.ndarray]] = {}
        self._arrays = _tree_arrays(root, joints)
        self._fingers = lru_cache(maxsize=64)(self._finger_values)

    @classmethod
    def from_urdf(cls, robot, root: str, prefix: str) -> ArmTree:
        """Collect the arm subtree of a parsed ``urdf_parser_py`` robot (depth first)."""
        first = robot.joint_map.get(f"{prefix}_shoulder_pan_joint")
        if first is None or first.parent != root:
            raise AssemblyError(f"URDF has no {prefix}_shoulder_pan_joint under {root}")
        joints, stack = [], [first]
        while stack:
            joint = stack.pop()
            joints.append(_tree_joint(joint))
            for name, _child in robot.child_map.get(joint.child, []):
                stack.append(robot.joint_map[name])
        return cls(root, joints, prefix)

    def chain(self, tip: str) -> list[TreeJoint]:
        """Joints from the root to ``tip``, root first (cached)."""
        if tip not in self._chains:
            out, link = [], tip
            while link != self.root:
                if link not in self._by_child:
                    raise AssemblyError(f"link {tip!r} is not in the {self.prefix} arm tree")
                out.append(self._by_child[link])
                link = out[-1].parent
            self._chains[tip] = out[::-1]
        return self._chains[tip]

    def folded_chain(self, tip: str) -> tuple[list[tuple[np.ndarray, TreeJoint]], np.ndarray]:
        """The chain to ``tip`` with fixed joints merged (cached).

        Returns
        -------
        steps : list of ((4, 4) ndarray, TreeJoint)
            For each movable joint: the transform from the previous movable joint, the joint.
        tail : (4, 4) ndarray
            Last movable joint -> ``tip``.
        """
        if tip not in self._folded:
            steps, pending = [], np.eye(4)
            for joint in self.chain(tip):
                pending = pending @ joint.origin
                if joint.kind != "fixed":
                    steps.append((pending, joint))
                    pending = np.eye(4)
            self._folded[tip] = (steps, pending)
        return self._folded[tip]

    def chain_pose(self, values: dict[str, float], tip: str) -> np.ndarray:
        """Pose (4, 4) of ``tip`` in the root frame; joints missing from ``values`` are 0."""
        steps, tail = self.folded_chain(tip)
        pose = np.eye(4)
        for origin, joint in steps:
            pose = pose @ origin @ joint.motion(values.get(joint.name, 0.0))
        return pose @ tail

    def link_poses(self, values: dict[str, float]) -> dict[str, np.ndarray]:
        """Pose (4, 4) of every link of the subtree; mimic joints follow their leader."""
        parents, origins, axes, kinds = self._arrays
        vector = np.empty(len(self.joints))
        for k, joint in enumerate(self.joints):
            if joint.mimic is not None:
                leader, multiplier, offset = joint.mimic
                vector[k] = multiplier * values.get(leader, 0.0) + offset
            else:
                vector[k] = values.get(joint.name, 0.0)
        poses = fk_kernel.tree_poses(parents, origins, axes, kinds, vector)
        return {joint.child: poses[k] for k, joint in enumerate(self.joints)}

    def finger_values(self, gap: float) -> dict[str, float]:
        """Finger joint angle (rad) and gap joint value (m) for a finger opening ``gap`` (m).

        The fingers are parallel-link: the tip moves out by ``x sin(a) + y (cos(a) - 1)`` per
        side, with (x, y) the finger -> tip offset from the URDF. Cached per gap (a check of the
        arm asks for the same few openings thousands of times).
        """
        return dict(self._fingers(float(gap)))

    def _finger_values(self, gap: float) -> tuple:
        finger = self._by_child[f"{self.prefix}_gripper_l_finger_tip_link"]
        x, y = finger.origin[0, 3], finger.origin[1, 3]
        lead = self._by_child[f"{self.prefix}_gripper_l_finger_link"]
        angles = np.linspace(0.0, 0.548 if lead.kind == "revolute" else 0.0, 200)
        gaps = 2.0 * (x * np.sin(angles) + y * (np.cos(angles) - 1.0))
        angle = float(np.interp(gap, gaps, angles))
        return ((lead.name, angle), (f"{self.prefix}_gripper_joint", float(gap)))

    def arm_geometry(self, joint_names, tool_link: str) -> ArmGeometry:
        """Link offsets for the closed-form IK; checks the chain has the PR2 arm layout."""
        steps, tail = self.folded_chain(tool_link)
        movable = [joint for _origin, joint in steps]
        offsets = [origin for origin, _joint in steps] + [tail]
        _check_layout(movable, offsets, joint_names)
        x = [float(o[0, 3]) for o in offsets]
        return ArmGeometry(offsets[0][:3, 3].copy(), x[1], x[2] + x[3], x[4] + x[5], x[6] + x[7])


def _tree_arrays(root: str, joints: list[TreeJoint]) -> tuple[np.ndarray, ...]:
    """(parents, origins, axes, kinds) of parent-first ``joints`` for :func:`fk_kernel.tree_poses`."""
    index = {joint.child: k for k, joint in enumerate(joints)}
    parents = np.array([-1 if j.parent == root else index[j.parent] for j in joints], dtype=np.int64)
    revolute, prismatic = fk_kernel.REVOLUTE, fk_kernel.PRISMATIC
    codes = {"revolute": revolute, "continuous": revolute, "prismatic": prismatic}
    kinds = np.array([codes.get(j.kind, fk_kernel.FIXED) for j in joints], dtype=np.int64)
    origins = np.array([j.origin for j in joints], dtype=float).reshape(-1, 4, 4)
    axes = np.array([j.axis for j in joints], dtype=float).reshape(-1, 3)
    return parents, origins, axes, kinds


def _check_layout(movable, offsets, joint_names) -> None:
    names = tuple(j.name for j in movable)
    if names != tuple(joint_names):
        raise AssemblyError(f"arm chain joints {names} differ from {tuple(joint_names)}")
    for joint, axis in zip(movable, _EXPECTED_AXES, strict=True):
        if not np.allclose(joint.axis, _AXIS_NAMES[axis]):
            raise AssemblyError(f"closed-form IK needs {joint.name} axis {axis}")
    for i, offset in enumerate(offsets):
        if not np.allclose(offset[:3, :3], np.eye(3)):
            raise AssemblyError("closed-form IK needs unrotated joint origins")
        if i > 0 and not np.allclose(offset[1:3, 3], 0.0):
            raise AssemblyError("closed-form IK needs link offsets along x only")
