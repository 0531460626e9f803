"""SE(3) helpers on 4x4 homogeneous matrices (metres, radians).

Euler convention everywhere: ``[x, y, z, alpha, beta, gamma]`` with
``R = Rz(gamma) @ Ry(beta) @ Rx(alpha)`` about fixed axes, as URDF ``rpy`` and the Motion
Strategy Library's 3D rigid bodies use. Quaternions are ROS order ``(x, y, z, w)``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def pose_from_xyzrpy(values) -> np.ndarray:
    """``[x, y, z, alpha, beta, gamma]`` (6,) -> 4x4 pose."""
    v = np.asarray(values, dtype=float).reshape(6)
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xyz", v[3:]).as_matrix()
    pose[:3, 3] = v[:3]
    return pose


def xyzrpy_from_pose(pose: np.ndarray) -> np.ndarray:
    """4x4 pose -> ``[x, y, z, alpha, beta, gamma]`` (6,)."""
    rpy = Rotation.from_matrix(pose[:3, :3]).as_euler("xyz")
    return np.concatenate([pose[:3, 3], rpy])


def pose_from_quat(position, quat_xyzw) -> np.ndarray:
    """Position (3,) and quaternion (x, y, z, w) -> 4x4 pose."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()
    pose[:3, 3] = np.asarray(position, dtype=float)
    return pose


def quat_from_pose(pose: np.ndarray) -> np.ndarray:
    """4x4 pose -> quaternion (x, y, z, w) (4,)."""
    return Rotation.from_matrix(pose[:3, :3]).as_quat()


def translation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """Pure translation as a 4x4 pose."""
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return pose


def rotation_about(axis, angle: float) -> np.ndarray:
    """Pure rotation by ``angle`` rad about unit ``axis`` (3,) as a 4x4 pose."""
    pose = np.eye(4)
    axis = np.asarray(axis, dtype=float)
    pose[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
    return pose


def invert(pose: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    inv = np.eye(4)
    rot_t = pose[:3, :3].T
    inv[:3, :3] = rot_t
    inv[:3, 3] = -rot_t @ pose[:3, 3]
    return inv


def rotation_angle(rot_a: np.ndarray, rot_b: np.ndarray | None = None) -> float:
    """Angle (rad) of rotation ``rot_a`` or of the relative rotation ``rot_a^T rot_b`` (3x3)."""
    rel = rot_a if rot_b is None else rot_a.T @ rot_b
    cos = (np.trace(rel) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, cos))))


def pose_error(actual: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(position error m, orientation error rad) between two 4x4 poses."""
    pos = float(np.linalg.norm(actual[:3, 3] - target[:3, 3]))
    return pos, rotation_angle(actual[:3, :3], target[:3, :3])


def interpolate(pose_a: np.ndarray, pose_b: np.ndarray, fractions) -> list[np.ndarray]:
    """Poses on the screw-free path a -> b (linear position, slerp rotation) at ``fractions``."""
    rots = Rotation.from_matrix(np.stack([pose_a[:3, :3], pose_b[:3, :3]]))
    slerp = Slerp([0.0, 1.0], rots)
    out = []
    for s, rot in zip(fractions, slerp(np.asarray(fractions, dtype=float)).as_matrix()):
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = (1.0 - s) * pose_a[:3, 3] + s * pose_b[:3, 3]
        out.append(pose)
    return out


def interpolation_steps(pose_a, pose_b, max_step_m: float, max_step_rad: float) -> int:
    """Number of equal segments so that no segment moves more than the given steps."""
    dpos, drot = pose_error(pose_a, pose_b)
    return max(1, math.ceil(max(dpos / max_step_m, drot / max_step_rad) - 1e-9))


def densify(poses: list[np.ndarray], max_step_m: float, max_step_rad: float) -> list[np.ndarray]:
    """Insert poses so that consecutive poses differ by at most the given steps."""
    out = [poses[0]]
    for a, b in itertools.pairwise(poses):
        n = interpolation_steps(a, b, max_step_m, max_step_rad)
        out.extend(interpolate(a, b, np.arange(1, n + 1) / n))
    return out


def across_axes(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) across the unit ``axis`` (3,), right-handed with it: the one
    nearest the z axis (or x, for an axis near z) first, then ``axis x`` that one."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = ref - (ref @ axis) * axis
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 pose to points (N, 3) -> (N, 3)."""
    return points @ pose[:3, :3].T + pose[:3, 3]


def is_finite_pose(pose: np.ndarray) -> bool:
    """True for a finite 4x4 rigid transform (orthonormal rotation, last row 0 0 0 1)."""
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        return False
    rot = pose[:3, :3]
    return bool(
        np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)
        and np.isclose(np.linalg.det(rot), 1.0, atol=1e-6)
        and np.allclose(pose[3], (0, 0, 0, 1))
    )
