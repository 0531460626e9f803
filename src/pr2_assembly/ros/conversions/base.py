"""The mobile base: measured base tracks and base plans <-> messages."""

from __future__ import annotations

import numpy as np

from pr2_assembly.ros.conversions.plans import trajectory_to_msg


def track_to_msg(track: np.ndarray, times: np.ndarray):
    """Base poses (M, 3) ``(x, y, yaw)`` measured at ``times`` (M,) s -> trajectory_msgs/JointTrajectory
    of the virtual joints odom_x, odom_y, odom_theta."""
    from types import SimpleNamespace

    from pr2_assembly.robot.base import BASE_JOINTS

    return trajectory_to_msg(SimpleNamespace(joint_names=BASE_JOINTS, times=times, positions=track))


def msg_to_track(msg) -> np.ndarray:
    """The base poses (M, 3) of a measured base trajectory (joints odom_x, odom_y, odom_theta)."""
    from pr2_assembly.robot.base import BASE_JOINTS

    if not msg.points:
        return np.zeros((0, 3))
    columns = [list(msg.joint_names).index(n) for n in BASE_JOINTS]
    return np.array([[p.positions[c] for c in columns] for p in msg.points], dtype=float)
