"""The cached torso chain gives the uncached torso pose bit for bit (plans must not change)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pr2_assembly.model import PACKAGE_ROOT, load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.robot import gripper, robot_model
from pr2_assembly.robot.kinematic_tree import origin_matrix


def _uncached(task) -> np.ndarray:
    joints = robot_model.robot_urdf().joint_map
    lift = origin_matrix(joints["torso_lift_joint"].origin)
    lift[:3, 3] += task.robot.torso_height * np.asarray(joints["torso_lift_joint"].axis, dtype=float)
    return task.robot.base_pose @ origin_matrix(joints["base_footprint_joint"].origin) @ lift


@pytest.mark.parametrize("height", [0.0, 0.1234567, 0.3])
@pytest.mark.parametrize("base", [(0, 0, 0, 0, 0, 0), (0.31, -1.7, 0, 0, 0, 2.5)])
def test_the_torso_pose_is_the_uncached_chain_bit_for_bit(height, base):
    task = load_task(PACKAGE_ROOT / "worlds" / "island_table")
    robot = dataclasses.replace(task.robot, torso_height=height, base_pose=pose_from_xyzrpy(base))
    task = dataclasses.replace(task, robot=robot)
    assert np.array_equal(gripper.torso_pose(task), _uncached(task))


def test_the_cached_chain_cannot_be_changed_by_a_caller():
    footprint, lift = gripper._torso_chain(0.2)
    with pytest.raises(ValueError):
        lift[2, 3] = 5.0
    assert not footprint.flags.writeable
