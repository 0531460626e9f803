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


def _released(off_axis_m=OFF_AXIS_M):
    """(sim, tool pose (4, 4)) right after the gripper opened with its fingertip in the block
    (``off_axis_m`` - 5.1 mm deep before the opening, 1 mm less after)."""
    sim = Simulation(load_task(robot_model.package_root() / "worlds" / "three_blocks"))
    tool = sim.part_poses()[PART] @ sim.task.part(PART).grasp("top_y").tool_in_part
    tool = tool @ translation(0.0, off_axis_m, 0.0)
    sim.command_gripper(SIDE, OPEN_GAP_M, 50.0)
    sim.parts[PART].ignore_side.add(SIDE)  # held until now: the grasp stood for the contacts
    sim.set_arm_positions(SIDE, _ik(sim, tool))
    assert abs(_tip_depth(sim) - (off_axis_m - 0.0051)) < 1e-4  # the set-up: 6.9 mm inside at 12 mm
    sim.command_gripper(SIDE, OPEN_GAP_M + 0.002, 50.0)
    return sim, tool


def _tip_depth(sim) -> float:
    tip = [g for g in sim.robot.arms[SIDE].gripper.geoms if g.link == TIP]
    return sim_release.depth(tip, sim.parts[PART].geoms)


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
    assert max(speeds) < 0.001  # was 0.5 m/s (max_correcting_vel) and 18 mm in 0.1 s; woken by a
    # contact a ulp past its margin it fell freely for a step (9.8e-3 m/s): MARGIN_SLACK_M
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


def test_the_tip_driven_deeper_than_at_the_release_pushes_the_block():
    sim, tool = _released()
    start, at_release = _position(sim), _tip_depth(sim)
    assert max(sim.parts[PART].release_overlaps[(SIDE, TIP)].margins.values()) == pytest.approx(at_release)
    _move(sim, tool, tool @ translation(0.0, 0.012, 0.0))  # 12 mm deeper into the block
    assert _position(sim)[1] - start[1] > 0.01  # was 0.0 mm: the ignored tip passed through it
    assert _tip_depth(sim) < at_release + 0.0005  # it pushes by the excess: no deeper than then


@pytest.mark.parametrize(("off_axis_m", "kept"), [(0.0064, False), (0.0068, True)])
def test_only_a_link_deeper_than_the_tolerance_at_the_release_keeps_a_margin(off_axis_m, kept):
    sim, _tool = _released(off_axis_m)  # 0.3 mm and 0.7 mm inside after the opening
    depth = _tip_depth(sim)
    assert (depth > sim_release.RELEASE_TOLERANCE_M) == kept
    assert abs(depth - sim_release.RELEASE_TOLERANCE_M) > 1e-4
    assert ((SIDE, TIP) in sim.parts[PART].release_overlaps) == kept


def test_the_margin_ends_after_the_link_is_apart_for_the_clear_time():
    sim, _tool = _released()
    part, needed = sim.parts[PART], round(sim_release.RELEASE_CLEAR_S / sim.settings.step_s)
    far = [g for g in sim.robot.arms["left"].gripper.geoms if g.link == "l_gripper_l_finger_tip_link"]
    margins = {(id(far[0]), id(part.geoms[0])): 0.003}
    part.release_overlaps[("left", "l_gripper_l_finger_tip_link")] = sim_release.Overlap(far, margins)
    for _ in range(needed - 1):
        sim_release.update(sim)  # the left tip is a metre from the block: apart each step
    apart = part.release_overlaps[("left", "l_gripper_l_finger_tip_link")]
    assert (apart.clear_steps, max(apart.margins.values())) == (needed - 1, 0.0)  # the margin shrank to 0
    sim_release.update(sim)
    assert ("left", "l_gripper_l_finger_tip_link") not in part.release_overlaps
    assert (SIDE, TIP) in part.release_overlaps  # still inside: kept


def test_a_link_back_inside_before_the_clear_time_starts_the_count_over():
    sim, _tool = _released()
    inside = sim.parts[PART].release_overlaps[(SIDE, TIP)]
    inside.clear_steps = round(sim_release.RELEASE_CLEAR_S / sim.settings.step_s) - 1  # one step short
    sim_release.update(sim)
    assert inside.clear_steps == 0
    assert sim.parts[PART].release_overlaps[(SIDE, TIP)] is inside


def test_closing_on_nothing_keeps_the_margin_and_does_not_kick():
    sim, _tool = _released()
    start = _position(sim)
    closed = sim.command_gripper(SIDE, OPEN_GAP_M + 0.001, 50.0)  # 1 mm: short of the block
    assert closed.message == "closed on nothing"
    assert (SIDE, TIP) in sim.parts[PART].release_overlaps  # forgot it: the tip kicked the block
    speeds = []
    for _ in range(round(0.1 / sim.settings.step_s)):
        sim.step(1)
        speeds.append(np.linalg.norm(sim.parts[PART].body.getLinearVel()))
    assert max(speeds) < 0.1  # the tip closes 0.5 mm deeper: pushed by that; dropped: 0.49 m/s
    assert np.linalg.norm(_position(sim) - start) < 0.001  # 0.4 mm; dropped: 17.7 mm
