"""A release with a fingertip still inside the part (sim_release): no kick, the rest collides.

The set-up stands for a part that fell with a finger while held: block_a (5 cm) rests on the
table, the right gripper open at 6 cm around its top with the tool 12 mm off along the closing
axis, so the -y fingertip is 6.9 mm inside the block, and the block ignores that arm (as a held
or slipped part does). Then the gripper opens by 2 mm: the release.
"""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.arm_planning import timing
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import interpolate, translation
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.simulation import sim_release
from pr2_assembly.simulation.simulation import Simulation

PART, SIDE, TIP = "block_a", "right", "r_gripper_r_finger_tip_link"
OPEN_GAP_M, OFF_AXIS_M = 0.06, 0.012


def _released():
    """(sim, tool pose (4, 4)) right after the gripper opened with its fingertip in the block."""
    sim = Simulation(load_task(robot_model.package_root() / "worlds" / "three_blocks"))
    tool = sim.part_poses()[PART] @ sim.task.part(PART).grasp("top_y").tool_in_part
    tool = tool @ translation(0.0, OFF_AXIS_M, 0.0)
    sim.command_gripper(SIDE, OPEN_GAP_M, 50.0)
    sim.parts[PART].ignore_side.add(SIDE)  # held until now: the grasp stood for the contacts
    sim.set_arm_positions(SIDE, _ik(sim, tool))
    tip = [g for g in sim.robot.arms[SIDE].gripper.geoms if g.link == TIP]
    assert sim_release.depth(tip, sim.parts[PART].geoms) > 0.005  # the set-up: 6.9 mm inside
    sim.command_gripper(SIDE, OPEN_GAP_M + 0.002, 50.0)
    return sim, tool


def _ik(sim, tool, seed=None) -> np.ndarray:
    result = ArmKinematics(SIDE).ik(np.linalg.inv(torso_pose(sim.task)) @ tool, seed)
    assert result.success, result.message
    return result.q


def _move(sim, start, end) -> None:
    """Drive the right tool along a straight line, slowly (half the joint limits)."""
    q = [sim.robot.q[:7].copy()]
    for tool in interpolate(start, end, np.linspace(0.0, 1.0, 10))[1:]:
        q.append(_ik(sim, tool, q[-1]))
    names = robot_model.arm_joint_names(SIDE)
    limits = [robot_model.moveit_joint_limits(name) for name in names]
    vmax, amax = [0.5 * v for v, _a in limits], [0.5 * a for _v, a in limits]
    result = sim.execute(timing.time_parameterize(np.asarray(q), vmax, amax, joint_names=names))
    assert result.success, result.message
    sim.step(100)


def _position(sim) -> np.ndarray:
    return sim.part_poses()[PART][:3, 3].copy()


@pytest.fixture(scope="module")
def released():
    return _released()


def test_a_fingertip_inside_the_part_at_the_release_does_not_kick_it(released):
    sim, _tool = released
    start, speeds = _position(sim), []
    for _ in range(round(0.1 / sim.settings.step_s)):
        sim.step(1)
        speeds.append(np.linalg.norm(sim.parts[PART].body.getLinearVel()))
    assert max(speeds) < 0.05  # was 0.5 m/s (max_correcting_vel) and 18 mm in 0.1 s
    assert np.linalg.norm(_position(sim) - start) < 0.001
    assert (SIDE, TIP) in sim.parts[PART].release_overlaps  # still inside: still ignored


def test_a_link_apart_at_the_release_collides_and_the_ignoring_ends_once_apart():
    sim, tool = _released()
    start = _position(sim)
    away = tool @ translation(0.0, -0.015, 0.0)  # the tip out of the block, the other clear of it
    _move(sim, tool, away)
    assert not sim.parts[PART].release_overlaps
    assert np.linalg.norm(_position(sim) - start) < 0.001
    _move(sim, away, tool @ translation(0.0, 0.01, 0.0))  # the tip comes back at the -y face
    pushed = _position(sim) - start
    assert pushed[1] > 0.005  # it collides now: the block went +y with it


def test_the_other_fingertip_pushes_the_part_while_the_one_inside_is_ignored():
    sim, tool = _released()
    start = _position(sim)
    _move(sim, tool, tool @ translation(0.0, -0.04, 0.0))  # the +y tip was 18 mm clear
    assert _position(sim)[1] - start[1] < -0.01


def test_closing_the_hand_ends_the_ignoring(released):
    sim, _tool = released
    assert sim.parts[PART].release_overlaps
    sim.command_gripper(SIDE, 0.0, 50.0)
    assert not sim.parts[PART].release_overlaps
