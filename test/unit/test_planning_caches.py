"""Caches of work that planning repeats for every candidate give the uncached answers bit for
bit (plans must not change): the torso chain of every reach filter, the contact patch of every
grasp check."""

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


def test_a_cached_contact_patch_is_the_probed_one():
    from pr2_assembly.arm_planning import grasp_load

    task = load_task(PACKAGE_ROOT / "worlds" / "table")
    part = next(p for p in task.parts if p.grasps)
    for grasp in part.grasps:
        first = grasp_load.contact_patch(part.mesh, grasp)
        probed = grasp_load._probe_patch(part.mesh, grasp)
        assert grasp_load.contact_patch(part.mesh, grasp) is first  # the second ask is the cache's
        assert (first is None) == (probed is None)
        if first is not None:
            assert np.array_equal(first.centre, probed.centre) and (first.lx, first.lz) == (
                probed.lx,
                probed.lz,
            )
            with pytest.raises(ValueError):
                first.centre[0] = 1.0  # shared between callers: read-only


def test_a_moved_grasp_is_probed_again():
    from pr2_assembly.arm_planning import grasp_load

    task = load_task(PACKAGE_ROOT / "worlds" / "table")
    part = next(p for p in task.parts if p.grasps)
    grasp = part.grasps[0]
    moved = dataclasses.replace(
        grasp, tool_in_part=grasp.tool_in_part @ pose_from_xyzrpy((0, 0, 0.01, 0, 0, 0))
    )
    assert grasp_load.contact_patch(part.mesh, moved) is not grasp_load.contact_patch(part.mesh, grasp)
