"""The simulator carries a squeezed part: FurnitureBench's square-table leg at life size (scale 4,
2.4 kg) stands on a table, both closed grippers press its opposite sides by the squeeze depth of
the force friction needs, and both arms lift and carry it together. Nothing attaches it to the
grippers: ODE's contact friction carries the weight, and the pads' spin friction
(:mod:`pr2_assembly.simulation.sim_squeeze`) what a point contact cannot."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.arm_planning import timing
from pr2_assembly.arm_planning.squeeze import (
    pressed,
    squeeze_carries,
    squeeze_depth_m,
    squeeze_force_n,
    squeeze_proposals,
)
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import Obstacle, Part, RobotSetup, Task
from pr2_assembly.model.geometry import pose_error, translation
from pr2_assembly.model.shapes import boxes_mesh
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.task import DEFAULT_DENSITY
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.simulation.sim_robot import ARM_GAINS
from pr2_assembly.simulation.sim_squeeze import SpinFriction
from pr2_assembly.simulation.simulation import Simulation

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
WORLDS = robot_model.package_root() / "worlds"
SIDES = ("right", "left")
TABLE_TOP_M = 0.62
UPRIGHT = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # leg's y up
MU = 0.7  # the simulator's contact friction (SimSettings.mu)


@pytest.fixture(scope="module")
def setup():
    """The leg upright on a table 0.62 m in front of the robot, and the squeeze that carries it
    there (axis across the robot), each arm's grasp pressed by its squeeze depth."""
    return squeezed_on_table("square_table", "square_table_leg1")


def squeezed_on_table(model: str, name: str, turn: bool = False):
    """Part ``name`` of ``model`` at life size, upright (its y up) on a table 0.62 m in front of
    the robot, and the first squeeze across the robot that carries it there and both arms
    reach (``turn``: the part turned about the vertical to put each squeeze's axis across):
    ``(task, squeeze, grasps pressed by their depth, force, kins, torso_inv)``."""
    mesh = next(s for s in furniture_bench_source(model, 4.0) if s.name == name).mesh
    mass = DEFAULT_DENSITY * solid_volume(mesh)
    upright = translation(0.62, 0.0, TABLE_TOP_M - mesh.bounds[0][1]) @ UPRIGHT
    table = Obstacle("table", boxes_mesh([((0.6, 0.8, 0.04), (0.7, 0.0, TABLE_TOP_M - 0.02))]), "", np.eye(4))
    kins = {side: ArmKinematics(side) for side in SIDES}
    force = squeeze_force_n(mass, MU)
    for squeeze in squeeze_proposals(mesh):
        start = _across(upright, squeeze) if turn else upright
        task = Task("squeeze", WORLDS, (Part("leg", mesh, "", start, start, mass=mass),), (table,), None,
                    RobotSetup(np.eye(4), 0.2))  # fmt: skip
        torso_inv = np.linalg.inv(torso_pose(task))
        tools = [start @ g.tool_in_part for g in squeeze.grasps]
        if abs(tools[0][1, 0]) < 0.99 or not squeeze_carries(squeeze, mass, MU, start[:3, :3]):
            continue
        order = (0, 1) if tools[0][1, 3] < tools[1][1, 3] else (1, 0)  # the right hand on the right
        grasps = {}
        for side, k in zip(SIDES, order):
            solved = kins[side].ik(torso_inv @ tools[k], kins[side].mid)
            if not solved.success:
                break
            axis = (torso_inv @ tools[k])[:3, 0]
            depth = squeeze_depth_m(kins[side], solved.q, axis, force, [p for _j, p, _d in ARM_GAINS])
            grasps[side] = pressed(squeeze.grasps[k], depth)
        if len(grasps) == 2:
            return task, squeeze, grasps, force, kins, torso_inv
    pytest.fail(f"no squeeze of the upright {name} across the robot that both arms reach")


def _across(pose: np.ndarray, squeeze) -> np.ndarray:
    """``pose`` turned about the vertical through its origin so that the squeeze's axis lies
    along the world y (across the robot)."""
    axis = pose[:3, :3] @ squeeze.normals[0]
    turn = np.pi / 2 - np.arctan2(axis[1], axis[0])
    c, s = np.cos(turn), np.sin(turn)
    rotation = np.eye(4)
    rotation[:2, :2] = [[c, -s], [s, c]]
    return translation(*pose[:3, 3]) @ rotation @ translation(*-pose[:3, 3]) @ pose


def _path(kin, torso_inv, tools, q0) -> np.ndarray:
    q = [q0]
    for tool in tools:
        solved = kin.ik(torso_inv @ tool, q[-1])
        assert solved.success, solved.message
        q.append(solved.q)
    return np.array(q)


def _together(sim, kins, torso_inv, tools_of) -> timing.JointTrajectory:
    """One trajectory of both arms along their tool poses (a two-arm carry stays in step)."""
    names = kins["right"].joint_names + kins["left"].joint_names
    cols = [
        _path(kins[s], torso_inv, tools_of(s), sim.robot.q[k * 7 : k * 7 + 7].copy())
        for k, s in enumerate(SIDES)
    ]
    limits = [robot_model.moveit_joint_limits(n) for n in names]
    return timing.time_parameterize(np.hstack(cols), [v * 0.5 for v, _a in limits],
                                    [a * 0.5 for _v, a in limits], joint_names=names)  # fmt: skip


def _squeeze_and_carry(setup, spin: bool):
    """Approach with closed grippers, press, lift 10 cm, carry 15 cm back and 20 cm left: the
    leg's worst pose error against its hold in the right gripper, and the final state."""
    task, _squeeze, grasps, force, kins, torso_inv = setup
    sim = Simulation(task)
    start = task.part("leg").initial
    for side in SIDES:
        sim.command_gripper(side, 0.0)  # closed, holding nothing between the fingers
        back = start @ grasps[side].tool_in_part @ translation(-0.06)
        sim.set_arm_positions(side, _path(kins[side], torso_inv, [back], kins[side].mid)[-1])
    approach = np.linspace(0.0, 1.0, 8)
    in_face = _together(
        sim,
        kins,
        torso_inv,
        lambda s: [start @ grasps[s].tool_in_part @ translation(-0.06 * (1 - f)) for f in approach],
    )
    assert sim.execute(in_face).success
    pads = []  # kept: PyODE destroys a joint with its last reference
    for side in SIDES if spin else ():
        arm, leg = sim.robot.arms[side], sim.parts["leg"].body
        pads.append(SpinFriction(sim.world, arm.gripper.body, leg, arm.tool_pose()[:3, 0], force, MU))
    sim.step(300)
    held = np.linalg.inv(sim.robot.arms["right"].tool_pose()) @ sim.part_poses()["leg"]
    lift = [translation(0, 0, 0.1 * f) @ start for f in np.linspace(0, 1, 10)]
    carry = lift + [translation(-0.15 * f, 0.2 * f, 0.1) @ start for f in np.linspace(0, 1, 10)[1:]]
    errors = []
    sim.observer = lambda s: errors.append(
        pose_error(np.linalg.inv(s.robot.arms["right"].tool_pose()) @ s.part_poses()["leg"], held)
    )
    sim.observer_period_s = 0.02
    result = sim.execute(
        _together(sim, kins, torso_inv, lambda s: [p @ grasps[s].tool_in_part for p in carry])
    )
    sim.step(300)
    assert all(pad.motor.getBody(1) is not None for pad in pads)  # still pressing
    return result, np.array(errors), sim.part_poses()["leg"], start


def test_the_squeeze_presses_with_the_force_friction_needs(setup):
    task, squeeze, grasps, force, _kins, _torso_inv = setup
    mass = task.part("leg").mass
    assert 2 * MU * force == pytest.approx(2.0 * mass * 9.81)  # twice the weight
    for grasp in grasps.values():
        face = next(g for g in squeeze.grasps if g.name == grasp.name)
        depth = (grasp.tool_in_part[:3, 3] - face.tool_in_part[:3, 3]) @ face.tool_in_part[:3, 0]
        assert 0.0005 < depth < 0.005  # millimetres: the arm's stiffness along the squeeze


def test_both_arms_carry_the_squeezed_leg_within_a_few_millimetres_of_the_hold(setup):
    result, errors, final, start = _squeeze_and_carry(setup, spin=True)
    assert result.success, result.message
    assert len(errors) > 50
    assert errors[:, 0].max() < 0.003 and errors[:, 1].max() < 0.02  # m, rad over the whole carry
    np.testing.assert_allclose(final[:3, 3] - start[:3, 3], (-0.15, 0.2, 0.1), atol=0.005)


def test_point_contacts_alone_let_the_leg_swing_about_the_squeeze_axis(setup):
    """Why the pads' spin friction: without it the two contact points are a pivot."""
    _result, errors, _final, _start = _squeeze_and_carry(setup, spin=False)
    assert errors[:, 1].max() > 0.1
