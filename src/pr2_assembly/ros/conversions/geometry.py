"""Poses, vectors and transforms: 4x4 numpy arrays <-> geometry_msgs."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion, Transform, TransformStamped, Vector3

from pr2_assembly.model import frames
from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.geometry import is_finite_pose, pose_from_quat, quat_from_pose


def pose_to_msg(pose: np.ndarray) -> Pose:
    """4x4 pose -> geometry_msgs/Pose."""
    x, y, z = (float(v) for v in pose[:3, 3])
    qx, qy, qz, qw = (float(v) for v in quat_from_pose(pose))
    return Pose(position=Point(x, y, z), orientation=Quaternion(qx, qy, qz, qw))


def msg_to_pose(msg: Pose, field: str = "pose") -> np.ndarray:
    """geometry_msgs/Pose -> 4x4 pose; NaN or a zero quaternion raises RequestError naming ``field``."""
    quat = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
    position = np.array([msg.position.x, msg.position.y, msg.position.z])
    norm = np.linalg.norm(quat)
    if not np.all(np.isfinite(position)) or not np.isfinite(norm) or norm < 1e-6:
        raise RequestError(f"{field}: not a finite pose with a unit quaternion")
    pose = pose_from_quat(position, quat / norm)
    if not is_finite_pose(pose):
        raise RequestError(f"{field}: not a rigid transform")
    return pose


def vector_to_msg(vec) -> Vector3:
    """(3,) -> geometry_msgs/Vector3."""
    return Vector3(*(float(v) for v in vec))


def msg_to_vector(msg: Vector3, field: str) -> np.ndarray:
    """geometry_msgs/Vector3 -> unit (3,) vector; zero or NaN raises RequestError naming ``field``."""
    vec = np.array([msg.x, msg.y, msg.z], dtype=float)
    norm = np.linalg.norm(vec)
    if not np.isfinite(norm) or norm < 1e-9:
        raise RequestError(f"{field}: expected a non-zero finite direction")
    return vec / norm


def transform_stamped(pose: np.ndarray, parent: str, child: str, stamp) -> TransformStamped:
    """4x4 pose of ``child`` in ``parent`` -> geometry_msgs/TransformStamped."""
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    p = pose_to_msg(pose)
    msg.transform = Transform(
        translation=Vector3(p.position.x, p.position.y, p.position.z), rotation=p.orientation
    )
    return msg


def poses_to_pose_array(poses, stamp=None) -> PoseArray:
    """(N, 4, 4) -> geometry_msgs/PoseArray in the world frame."""
    msg = PoseArray(poses=[pose_to_msg(p) for p in poses])
    msg.header.frame_id = frames.WORLD
    if stamp is not None:
        msg.header.stamp = stamp
    return msg
