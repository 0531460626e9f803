"""The PR2 gripper's geometry: where the tool frame is, where the fingers open, ray hits.

A grasp is the ``gripper_tool_frame`` pose in the part frame (tool x = approach direction,
fingers close along tool y). Part and tool poses are 4x4 world arrays; units m, rad.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from pr2_assembly.model import Grasp, Task
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.kinematic_tree import origin_matrix

APPROACH_CLEARANCE_M = 0.02
"""Fingers open this much wider than the part before the approach."""


def torso_pose(task: Task) -> np.ndarray:
    """torso_lift_link in the world (4x4): base pose, URDF joint origins, torso height.

    ``base_footprint -> base_link -> torso_lift_link`` with the prismatic torso joint at
    ``task.robot.torso_height`` (m); 0.790675 m + height above the footprint, 5 cm back.
    """
    footprint, lift = _torso_chain(float(task.robot.torso_height))
    return task.robot.base_pose @ footprint @ lift  # the same products, in the same order, as uncached


@lru_cache(maxsize=16)
def _torso_chain(torso_height: float) -> tuple[np.ndarray, np.ndarray]:
    """``base_footprint -> base_link`` and ``base_link -> torso_lift_link`` (read-only 4x4s).

    Cached: base planning builds a reach filter for every candidate station and grasp (over
    100,000 for a six-part shelf), and parsing the URDF origins was a third of its time."""
    joints = robot_model.robot_urdf().joint_map
    lift = origin_matrix(joints["torso_lift_joint"].origin)
    lift[:3, 3] += torso_height * np.asarray(joints["torso_lift_joint"].axis, dtype=float)
    footprint = origin_matrix(joints["base_footprint_joint"].origin)
    footprint.flags.writeable = lift.flags.writeable = False
    return footprint, lift


def gripper_poses(part_poses, grasp: Grasp) -> np.ndarray:
    """World tool-frame poses (N, 4, 4) for part poses (N, 4, 4) or one pose (4, 4)."""
    return np.asarray(part_poses, dtype=float) @ grasp.tool_in_part


def gripper_poses_in_torso(task: Task, part_poses, grasp: Grasp) -> np.ndarray:
    """Tool-frame poses in torso_lift_link (N, 4, 4): ``inv(T_world_torso) @ part @ grasp``."""
    return invert(torso_pose(task)) @ gripper_poses(part_poses, grasp)


def offset_along_approach(tool_poses, distance: float) -> np.ndarray:
    """Tool poses moved ``distance`` (m) along their own -x (backed off from the grasp)."""
    back = np.eye(4)
    back[0, 3] = -distance
    return np.asarray(tool_poses, dtype=float) @ back


def open_width(grasp: Grasp) -> float:
    """Finger opening (m) before closing on ``grasp``: width + clearance, within the gripper."""
    return float(min(grasp.width + APPROACH_CLEARANCE_M, 0.09))


def release_widths(grasp: Grasp) -> tuple[float, float]:
    """Finger openings (m) to let go of ``grasp`` by, widest first: :func:`open_width`, then
    half its clearance. A finger under a part held near a surface (a drawer's front panel held
    above and below, 4 cm over the table) meets that surface when it opens the full 2 cm and
    backs out; opened 1 cm it still clears the part by 5 mm a side."""
    return open_width(grasp), float(min(grasp.width + APPROACH_CLEARANCE_M / 2, 0.09))


def ray_hits(triangles: np.ndarray, origin: np.ndarray, direction: np.ndarray):
    """Distances (M,) and triangle indices of a ray's hits (Moller-Trumbore, both faces)."""
    v0, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    qv = np.cross(s, e1)
    v = (qv @ direction) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-7)
    index = np.nonzero(hit)[0]
    return t[index], index
