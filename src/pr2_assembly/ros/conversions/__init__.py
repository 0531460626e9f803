"""Conversions between library types (4x4 numpy poses, dataclasses) and ROS messages, in one place.

:mod:`.geometry` (poses, vectors, transforms), :mod:`.plans` (steps, paths, trajectories, motions,
joint positions, grasps), :mod:`.station` (a station's view of the task, issue 16), :mod:`.base`
(measured base tracks, base plans); everything is re-exported here.
"""

from pr2_assembly.ros.conversions.base import (
    base_plan_fields,
    msg_to_base_plan,
    msg_to_track,
    track_to_msg,
)
from pr2_assembly.ros.conversions.geometry import (
    msg_to_pose,
    msg_to_vector,
    pose_to_msg,
    poses_to_pose_array,
    transform_stamped,
    vector_to_msg,
)
from pr2_assembly.ros.conversions.plans import (
    grasp_to_msg,
    joints_to_msg,
    motion_to_msg,
    msg_to_grasp,
    msg_to_joints,
    msg_to_motion,
    msg_to_path,
    msg_to_step,
    msg_to_trajectory,
    path_to_msg,
    step_to_msg,
    trajectory_to_msg,
)
from pr2_assembly.ros.conversions.station import (
    msg_to_station,
    station_to_msg,
)

__all__ = [
    "base_plan_fields",
    "grasp_to_msg",
    "joints_to_msg",
    "motion_to_msg",
    "msg_to_base_plan",
    "msg_to_grasp",
    "msg_to_joints",
    "msg_to_motion",
    "msg_to_path",
    "msg_to_pose",
    "msg_to_station",
    "msg_to_step",
    "msg_to_track",
    "msg_to_trajectory",
    "msg_to_vector",
    "path_to_msg",
    "pose_to_msg",
    "poses_to_pose_array",
    "station_to_msg",
    "step_to_msg",
    "track_to_msg",
    "trajectory_to_msg",
    "transform_stamped",
    "vector_to_msg",
]
