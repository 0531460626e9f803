"""Idle arms sleep as kinematic bodies (sim_sleep): they hold still exactly, wake when commanded
or touched, and a run with sleeping arms ends where the same run with awake arms does."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.arm_planning import timing
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import translation
from pr2_assembly.robot import robot_model
from pr2_assembly.simulation import sim_robot, sim_sleep
from pr2_assembly.simulation.simulation import Simulation

WORLDS = robot_model.package_root() / "worlds"
RIGHT = robot_model.arm_joint_names("right")


def _swing(sim: Simulation) -> timing.JointTrajectory:
    start = sim.robot.q[:7].copy()
    path = [start, start + np.array([0.4, 0.3, -0.3, 0.4, 0.8, 0.3, 1.0]), start]
    limits = [robot_model.moveit_joint_limits(n) for n in RIGHT]
    return timing.time_parameterize(
        np.array(path), [v for v, _ in limits], [a for _, a in limits], joint_names=RIGHT
    )


def _kinematic(sim: Simulation, side: str) -> bool:
    return all(b.body.isKinematic() for b in sim.robot.arms[side].bodies)


@pytest.fixture
def sim():
    return Simulation(load_task(WORLDS / "table"))


def test_idle_arms_fall_asleep_and_hold_exactly_still(sim):
    sim.step(400)
    assert sim.arm_sleep.asleep == {"right", "left"}
    assert _kinematic(sim, "right") and _kinematic(sim, "left")
    q = sim.robot.q.copy()
    sim.step(500)
    assert np.array_equal(sim.robot.q, q)


def test_a_trajectory_wakes_its_arm_only_and_it_sleeps_again_after(sim):
    sim.step(400)
    result = sim.execute(_swing(sim))
    assert result.success and result.max_tracking_error_rad < 0.01
    assert "left" in sim.arm_sleep.asleep and "right" not in sim.arm_sleep.asleep
    assert not _kinematic(sim, "right")
    sim.step(400)
    assert "right" in sim.arm_sleep.asleep


def test_a_gripper_command_and_a_grasp_keep_the_arm_awake(sim):
    sim.step(400)
    sim.command_gripper("left", 0.06)  # 0.3 s of finger travel: longer than sleep_s
    assert "left" not in sim.arm_sleep.asleep and "right" in sim.arm_sleep.asleep
    sim.step(400)
    assert "left" in sim.arm_sleep.asleep


def test_a_falling_part_wakes_the_arm_it_lands_on(sim):
    sim.step(400)
    assert "left" in sim.arm_sleep.asleep
    tool = sim.robot.arms["left"].tool_pose()
    part = next(iter(sim.parts.values()))
    sim_robot.set_body_pose(part.body, translation(0.0, 0.0, 0.12) @ tool)
    part.wake()
    for _ in range(300):
        sim.step(1)
        if "left" not in sim.arm_sleep.asleep:
            break
    assert "left" not in sim.arm_sleep.asleep and not _kinematic(sim, "left")


def test_sleeping_arms_change_nothing_the_physics_does(sim, monkeypatch):
    """The same swing of the right arm with the left asleep and with both always awake."""
    sim.step(400)
    assert sim.execute(_swing(sim)).success
    assert "left" in sim.arm_sleep.asleep  # the left arm slept through the swing
    sim.step(200)
    asleep = (sim.robot.q.copy(), sim.robot.arms["right"].tool_pose())
    monkeypatch.setattr(sim_sleep.ArmSleep, "update", lambda self, every: None)
    awake = Simulation(sim.task)
    awake.step(400)
    assert not awake.arm_sleep.asleep
    assert awake.execute(_swing(awake)).success
    awake.step(200)
    np.testing.assert_allclose(awake.robot.q, asleep[0], atol=2e-3)
    np.testing.assert_allclose(awake.robot.arms["right"].tool_pose()[:3, 3], asleep[1][:3, 3], atol=1e-3)
