"""The simplified PR2 robot model: URDF loading, joint names and joint limits.

The model lives in ``urdf/pr2.urdf.xacro`` (split like pr2_description). This module runs
xacro on it, parses the result with ``urdf_parser_py`` and answers the joint questions the
planners ask. Limits follow MoveIt 1's ``jointBoundsFromURDF``: the safety-controller soft
limits, clipped to the hard limits; continuous joints are unbounded. Units: m, rad, s.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.model.frames import ARM_PREFIX
from pr2_assembly.robot.kinematic_tree import origin_matrix

_LOG = logging.getLogger(__name__)

PACKAGE_NAME = "pr2_assembly"
XACRO_FILE = Path("urdf") / "pr2.urdf.xacro"
PLAIN_URDF_FILE = Path("urdf") / "pr2.urdf"

ARM_JOINT_SUFFIXES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upper_arm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
"""Arm joints in chain order (torso_lift_link -> gripper), without the r_/l_ prefix."""

FRAME_LINK_SUFFIXES = ("_gripper_tool_frame", "_gripper_l_finger_tip_frame")
"""Links that are pure frames (no geometry, no inertia), as in pr2_description."""

DEFAULT_MAX_ACCELERATION = 1.0
"""MoveIt's acceleration bound (rad/s^2 or m/s^2) for joints missing from joint_limits.yaml."""

# pr2_moveit_config/config/joint_limits.yaml (reference 3.2): suffix -> (max_vel, max_acc).
_MOVEIT_LIMITS = {
    "r": {
        "shoulder_pan_joint": (1.0, 1.0),
        "shoulder_lift_joint": (1.0, 1.0),
        "upper_arm_roll_joint": (1.5, 2.0),
        "elbow_flex_joint": (1.5, 2.0),
        "forearm_roll_joint": (1.5, 5.0),
        "wrist_flex_joint": (1.5, 5.0),
        "wrist_roll_joint": (1.123352, 5.0),
    },
    "l": {
        "shoulder_pan_joint": (1.0, 1.0),
        "shoulder_lift_joint": (1.0, 1.0),
        "upper_arm_roll_joint": (1.5, 2.0),
        "elbow_flex_joint": (1.5, 2.0),
        "forearm_roll_joint": (1.5, 2.0),
        "wrist_flex_joint": (1.5, 2.0),
        "wrist_roll_joint": (1.5, 2.0),
    },
}


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity and effort limits of one joint.

    Attributes
    ----------
    lower, upper : float
        Position bounds (rad or m); ``-inf`` / ``inf`` for continuous joints.
    velocity : float
        Maximum speed (rad/s or m/s) from the URDF ``<limit velocity>``.
    effort : float
        Maximum effort (N m or N).
    continuous : bool
        True for continuous (unbounded, wrapping) joints.
    """

    lower: float
    upper: float
    velocity: float
    effort: float
    continuous: bool = False

    def contains(self, value: float, tol: float = 0.0) -> bool:
        """True if ``value`` lies in ``[lower - tol, upper + tol]``."""
        return self.lower - tol <= value <= self.upper + tol


def package_root() -> Path:
    """Root of the pr2_assembly package (source tree, else the installed share dir).

    Returns
    -------
    Path
        Folder holding ``urdf/pr2.urdf.xacro``.
    """
    root = Path(__file__).resolve().parents[3]
    if (root / XACRO_FILE).exists():
        return root
    import rospkg  # only needed for an installed package

    return Path(rospkg.RosPack().get_path(PACKAGE_NAME))


@lru_cache(maxsize=1)
def load_robot_description() -> str:
    """URDF XML text of the PR2 model (what ``robot_description`` holds).

    ``urdf/pr2.urdf`` is xacro's output with the checkout's path taken out (test_urdf checks it
    is current); it is read as it is unless a xacro file is newer (an edit not yet regenerated),
    then xacro runs. Running xacro cost every node 0.45 s of CPU at start.

    Returns
    -------
    str
        The URDF document.
    """
    root = package_root()
    plain = root / PLAIN_URDF_FILE
    sources = list((root / XACRO_FILE.parent).glob("*.xacro"))
    if plain.is_file() and all(src.stat().st_mtime <= plain.stat().st_mtime for src in sources):
        return plain.read_text()
    return expand_xacro()


@lru_cache(maxsize=1)
def expand_xacro() -> str:
    """URDF XML text produced by running xacro on ``urdf/pr2.urdf.xacro``."""
    import xacro

    path = package_root() / XACRO_FILE
    _LOG.debug("running xacro on %s", path)
    return xacro.process_file(str(path)).toprettyxml(indent="  ")


@lru_cache(maxsize=1)
def robot_urdf():
    """The parsed PR2 model (cached).

    Returns
    -------
    urdf_parser_py.urdf.URDF
    """
    from urdf_parser_py.urdf import URDF

    return URDF.from_xml_string(load_robot_description())


def write_plain_urdf(path: Path | None = None) -> Path:
    """Write the xacro output to ``urdf/pr2.urdf`` (or ``path``) for non-xacro tools.

    Returns
    -------
    Path
        The file written.
    """
    root = package_root()
    target = Path(path) if path is not None else root / PLAIN_URDF_FILE
    text = expand_xacro().replace(f"{root}/", "")
    target.write_text(text)
    return target


def side_prefix(side: str) -> str:
    """``"r"`` or ``"l"`` for ``side`` in ``"right"``, ``"left"``, ``"r"``, ``"l"``."""
    if side in ARM_PREFIX:
        return ARM_PREFIX[side]
    if side in ARM_PREFIX.values():
        return side
    raise AssemblyError(f"arm side must be 'right' or 'left', got {side!r}")


def arm_joint_names(side: str) -> tuple[str, ...]:
    """The 7 arm joint names of one side in chain order, e.g. ``r_shoulder_pan_joint`` first."""
    prefix = side_prefix(side)
    return tuple(f"{prefix}_{suffix}" for suffix in ARM_JOINT_SUFFIXES)


def is_frame_link(name: str) -> bool:
    """True for links that are pure frames (tool frame, finger-tip frame): no geometry."""
    return name.endswith(FRAME_LINK_SUFFIXES)


def _joint(name: str):
    joint = robot_urdf().joint_map.get(name)
    if joint is None:
        raise AssemblyError(f"no joint named {name!r} in the PR2 model")
    if joint.type == "fixed":
        raise AssemblyError(f"joint {name!r} is fixed and has no limits")
    return joint


def hard_joint_limits(name: str) -> JointLimits:
    """The URDF ``<limit>`` of a joint (continuous joints: unbounded)."""
    joint = _joint(name)
    limit = joint.limit
    if joint.type == "continuous":
        return JointLimits(-math.inf, math.inf, limit.velocity, limit.effort, True)
    return JointLimits(float(limit.lower), float(limit.upper), limit.velocity, limit.effort)


def joint_limits(name: str) -> JointLimits:
    """Planning limits of a joint: soft limits clipped to the hard limits (reference 1.3).

    Parameters
    ----------
    name : str
        Joint name, e.g. ``"r_elbow_flex_joint"``.

    Returns
    -------
    JointLimits
        Bounds are the hard limits where the joint has no safety controller.
    """
    hard = hard_joint_limits(name)
    safety = _joint(name).safety_controller
    if hard.continuous or safety is None:
        return hard
    lower = hard.lower if safety.soft_lower_limit is None else safety.soft_lower_limit
    upper = hard.upper if safety.soft_upper_limit is None else safety.soft_upper_limit
    lower, upper = max(hard.lower, lower), min(hard.upper, upper)
    return JointLimits(lower, upper, hard.velocity, hard.effort, False)


def moveit_joint_limits(name: str) -> tuple[float, float]:
    """(max_velocity, max_acceleration) as MoveIt would use them for the PR2.

    Arm joints come from pr2_moveit_config ``joint_limits.yaml`` (reference 3.2). Other joints
    (torso, gripper) use the URDF velocity and MoveIt's default acceleration of 1.0.

    Returns
    -------
    tuple of float
        Speed (rad/s or m/s) and acceleration (rad/s^2 or m/s^2).
    """
    prefix, _, suffix = name.partition("_")
    table = _MOVEIT_LIMITS.get(prefix, {})
    if suffix in table:
        return table[suffix]
    return hard_joint_limits(name).velocity, DEFAULT_MAX_ACCELERATION


@dataclass(frozen=True, eq=False)
class CollisionPrimitive:
    """One URDF ``<collision>`` primitive of a link: what the simulator and the planner both collide.

    Attributes
    ----------
    link : str
    kind : str
        ``"box"``, ``"cylinder"`` (axis = local z) or ``"sphere"``.
    size : tuple of float
        Box extents (x, y, z); cylinder (radius, length); sphere (radius,). Metres.
    origin : (4, 4) ndarray
        Pose of the primitive in the link frame.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    origin: np.ndarray

    def padded(self, margin: float) -> CollisionPrimitive:
        """The primitive grown by ``margin`` (m) on every side; it contains every point within
        ``margin`` of this one (the Minkowski sum with a ball)."""
        if self.kind == "cylinder":
            size = (self.size[0] + margin, self.size[1] + 2.0 * margin)
        elif self.kind == "box":
            size = tuple(v + 2.0 * margin for v in self.size)
        else:
            size = (self.size[0] + margin,)
        return CollisionPrimitive(self.link, self.kind, size, self.origin)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """How deep (m) each link-frame point (N, 3) lies inside the primitive (< 0: outside)."""
        local = (np.asarray(points, dtype=float) - self.origin[:3, 3]) @ self.origin[:3, :3]
        if self.kind == "box":
            return np.min(np.asarray(self.size) / 2.0 - np.abs(local), axis=1)
        if self.kind == "cylinder":
            radial = self.size[0] - np.hypot(local[:, 0], local[:, 1])
            return np.minimum(radial, self.size[1] / 2.0 - np.abs(local[:, 2]))
        return self.size[0] - np.linalg.norm(local, axis=1)


def _primitive(link_name: str, collision) -> CollisionPrimitive | None:
    geometry = collision.geometry
    kind = type(geometry).__name__.lower()
    if kind == "box":
        size = tuple(float(v) for v in geometry.size)
    elif kind == "cylinder":
        size = (float(geometry.radius), float(geometry.length))
    elif kind == "sphere":
        size = (float(geometry.radius),)
    else:
        _LOG.warning("link %s: %s collision geometry has no primitive; ignored", link_name, kind)
        return None
    return CollisionPrimitive(link_name, kind, size, origin_matrix(collision.origin))


@lru_cache(maxsize=256)
def collision_primitives(link_name: str) -> tuple[CollisionPrimitive, ...]:
    """The URDF collision boxes, cylinders and spheres of one link (cached; meshes are skipped).

    The one description of the robot's collision geometry: :mod:`sim_robot` builds its ODE geoms
    from it and :mod:`arm_collision` its (padded) FCL shapes.
    """
    link = robot_urdf().link_map[link_name]
    found = (_primitive(link_name, c) for c in link.collisions or [])
    return tuple(p for p in found if p is not None)


_HOME_RIGHT = (-1.3, 0.0, 0.0, -2.0, 0.0, -1.0, 0.0)
_HOME_LEFT = (1.3, 0.0, 0.0, -2.0, 0.0, -1.0, 0.0)  # mirror: pan, roll joints change sign
HOME_POSITIONS = {
    **dict(zip(arm_joint_names("right"), _HOME_RIGHT)),
    **dict(zip(arm_joint_names("left"), _HOME_LEFT)),
}
"""HOME: arms raised at the sides, elbows at shoulder height, forearms up: clear of every table (rad)."""


def home(side: str) -> np.ndarray:
    """HOME configuration (7,) of one arm, chain order."""
    return np.array([HOME_POSITIONS[name] for name in arm_joint_names(side)])


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO)
    _LOG.info("wrote %s", write_plain_urdf())
