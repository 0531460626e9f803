"""The ODE simulation: settling, trajectory tracking, grasp/carry/release, slipping, bad requests.

Stated bounds: a tracked trajectory (MoveIt PR2 limits) stays within 0.01 rad of its targets; a
block carried to its goal ends within 5 mm; a dropped box rests at its half height within 1 mm.
"""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import ode
import pytest
import trimesh

from pr2_assembly.arm_planning import timing
from pr2_assembly.model import Obstacle, Part, RobotSetup, Task, load_task
from pr2_assembly.model.errors import AssemblyError, RequestError
from pr2_assembly.model.geometry import interpolate, pose_error, pose_from_xyzrpy, translation
from pr2_assembly.model.shapes import boxes_mesh
from pr2_assembly.model.solids import solid_boxes, solid_shapes
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.robot_model import home
from pr2_assembly.scenes.kit_shapes import round_part, sheared_leg
from pr2_assembly.simulation.sim_contacts import held_play
from pr2_assembly.simulation.sim_grasp import Capacity, Patch
from pr2_assembly.simulation.simulation import Simulation

WORLDS = robot_model.package_root() / "worlds"
ARM_JOINTS = robot_model.arm_joint_names("right") + robot_model.arm_joint_names("left")
SQUEEZE_N = 50.0


# ----------------------------------------------------------------------------- helpers
def _timed(names, path, scale: float = 1.0) -> timing.JointTrajectory:
    limits = [robot_model.moveit_joint_limits(name) for name in names]
    vmax, amax = [v * scale for v, _a in limits], [a * scale for _v, a in limits]
    return timing.time_parameterize(np.asarray(path), vmax, amax, joint_names=names)


def _line(a, b, n: int = 10):
    return interpolate(a, b, np.linspace(0.0, 1.0, n))


class Arm:
    """IK-driven straight tool moves for one arm of a simulation (the test's own little planner)."""

    def __init__(self, sim: Simulation, side: str):
        self.sim, self.side, self.kin = sim, side, ArmKinematics(side)
        self.torso = torso_pose(sim.task)
        self.cols = slice(0, 7) if side == "right" else slice(7, 14)

    def ik(self, tool_world, seed=None) -> np.ndarray:
        result = self.kin.ik(np.linalg.inv(self.torso) @ tool_world, seed)
        assert result.success, result.message
        return result.q

    def path(self, tools) -> np.ndarray:
        q = [self.sim.robot.q[self.cols].copy()]
        for tool in tools:
            q.append(self.ik(tool, q[-1]))
        return np.array(q)

    def move(self, tools) -> timing.JointTrajectory:
        return _timed(self.kin.joint_names, self.path(tools), 0.5)


def _grasp(sim: Simulation, grasps, open_gap: float = 0.04):
    """Teleport each arm 8 cm behind its grasp, approach together, close: returns the grasp poses."""
    arms, tools = [], []
    for side, part_name, grasp_name in grasps:
        part = sim.task.part(part_name)
        tool = sim.part_poses()[part_name] @ part.grasp(grasp_name).tool_in_part
        arm = Arm(sim, side)
        sim.set_arm_positions(side, arm.ik(tool @ translation(-0.08)))
        sim.command_gripper(side, open_gap, SQUEEZE_N)
        arms.append(arm)
        tools.append(tool)
    result = sim.execute_many([arm.move(_line(t @ translation(-0.08), t)) for arm, t in zip(arms, tools)])
    assert result.success, result.message
    for side, part_name, _g in grasps:
        assert sim.command_gripper(side, 0.0, SQUEEZE_N).grasped == part_name
    return arms, tools


def _lift(sim: Simulation, arms, tools, height: float = 0.1):
    """Lift the tools straight up, all arms on one time scale (a two-arm carry must stay in step)."""
    path = np.hstack([arm.path(_line(t, translation(0, 0, height) @ t)) for arm, t in zip(arms, tools)])
    result = sim.execute(_timed(sum((arm.kin.joint_names for arm in arms), ()), path, 0.5))
    sim.step(500)
    return result


@pytest.fixture(scope="module")
def long_board_task() -> Task:
    """long_board with its start rails moved in to y = +-0.27: at +-0.34 the end_right grasp
    (y = -0.36) puts the lower finger inside the rail."""
    task = load_task(WORLDS / "long_board")
    rails = next(o for o in task.obstacles if o.name == "rails_start")
    height = task.part("long_board").initial[2, 3] - 0.01 - rails.pose[2, 3]  # under the 2 cm board
    mesh = boxes_mesh([((0.10, 0.06, height), (0.0, sy * 0.27, height / 2)) for sy in (-1, 1)])
    kept = tuple(o for o in task.obstacles if o is not rails)
    return dataclasses.replace(task, obstacles=(*kept, Obstacle("supports", mesh, "", rails.pose)))


def _state(sim: Simulation):
    return sim.time_s, sim.joint_positions(), sim.part_poses(), {s: a.gap for s, a in sim.robot.arms.items()}


# ----------------------------------------------------------------------------- physics
def test_box_dropped_on_the_floor_settles_at_its_half_height():
    floor = Obstacle("floor", boxes_mesh([((3.0, 3.0, 0.02), (0.0, 0.0, -0.01))]), "", np.eye(4))
    start = pose_from_xyzrpy([1.0, 0.0, 0.3, 0.1, 0.05, 0.3])
    box = Part("box", boxes_mesh([((0.2, 0.1, 0.06), (0, 0, 0))]), "", start, start, mass=0.72)
    task = Task("drop", WORLDS, (box,), (floor,), None, RobotSetup(np.eye(4), 0.2))
    sim = Simulation(task)
    sim.step(300)
    sim.run_until_settled(max_s=3.0)
    pose = sim.part_poses()["box"]
    assert abs(pose[2, 3] - 0.03) < 1e-3
    assert abs(pose[2, 2]) > 0.999  # lies flat on its largest face


def test_a_splayed_leg_stands_on_its_flat_end():
    """A leg 7 degrees out (convex, its oriented box tilted) stands on its flat foot in ODE as it
    does in the planners' exact mesh: slabs, not one tilted box standing on an edge and tipping."""
    leg = sheared_leg((0.085, 0.0, 0.0), (0.07, 0.0, 0.12), 0.03)
    boxes = solid_boxes(leg)
    assert len(boxes) > 1 and all(np.allclose(b.pose[:3, :3], np.eye(3)) for b in boxes)
    assert min(b.pose[2, 3] - b.extents[2] / 2 for b in boxes) == pytest.approx(0.0, abs=1e-9)
    floor = Obstacle("floor", boxes_mesh([((3.0, 3.0, 0.02), (0.0, 0.0, -0.01))]), "", np.eye(4))
    start = translation(1.0, 0.0, 0.0)
    part = Part("leg", leg, "", start, start, mass=0.065)
    sim = Simulation(Task("leg", WORLDS, (part,), (floor,), None, RobotSetup(np.eye(4), 0.2)))
    sim.step(1500)
    moved, turned = pose_error(sim.part_poses()["leg"], start)
    assert moved < 1e-3 and turned < np.radians(0.5)


def test_a_round_foot_is_about_its_diameter_across_at_every_angle():
    """A turned foot (8 cm across) is one cylinder in the shared solid; as boxes (the planners'
    grown probes) it is turned boxes that contain it: across them, at any angle, the width is 1
    to 1.08 diameter (one square box: up to 1.41); a square board stays one box."""
    foot = round_part([(0.04, 0.0), (0.04, 0.042), (0.032, 0.05)], 32)
    (cylinder,) = solid_shapes(foot)
    assert cylinder.kind == "cylinder" and cylinder.extents[0] == pytest.approx(0.08, abs=1e-4)
    boxes = solid_boxes(foot)
    assert len(boxes) == 4 and all(b.extents[2] == pytest.approx(0.05) for b in boxes)
    corners = np.array([[sx, sy, 0.0] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)])
    points = np.vstack([(corners * b.extents) @ b.pose[:3, :3].T + b.pose[:3, 3] for b in boxes])
    diameter = cylinder.extents[0]
    for angle in np.linspace(0.0, np.pi, 37):
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        width = np.ptp(points @ direction)
        assert diameter - 1e-9 <= width <= diameter / np.cos(np.pi / 8) + 1e-9
    assert len(solid_boxes(trimesh.creation.box((0.2, 0.2, 0.02)))) == 1


@pytest.mark.parametrize(
    "overlap, held, kept", [(5e-4, True, False), (5e-4, False, True), (2e-3, True, True)]
)
def test_a_held_part_slides_past_a_touching_neighbour_within_the_contact_tolerance(overlap, held, kept):
    """Two boards pressed ``overlap`` into each other: the ODE contacts of a board in hand are
    dropped up to the task's contact tolerance (1 mm, the planners' own), kept beyond it and
    always between parts nobody holds."""
    floor = Obstacle("floor", boxes_mesh([((3.0, 3.0, 0.02), (0.0, 0.0, -0.01))]), "", np.eye(4))
    board = boxes_mesh([((0.1, 0.1, 0.02), (0.0, 0.0, 0.0))])
    a, b = translation(1.0, 0.0, 0.3), translation(1.1 - overlap, 0.0, 0.3)
    parts = (Part("a", board, "", a, a, mass=0.1), Part("b", board, "", b, b, mass=0.1))
    sim = Simulation(Task("fit", WORLDS, parts, (floor,), None, RobotSetup(np.eye(4), 0.2)))
    assert sim.task.contacts.tolerance_m == pytest.approx(1e-3)
    if held:
        sim.grasps["left"] = types.SimpleNamespace(part="a")
    geoms = [(ga, gb) for ga in sim.parts["a"].geoms for gb in sim.parts["b"].geoms]
    found = [c for ga, gb in geoms for c in held_play(sim, ga, gb, ode.collide(ga, gb))]
    assert bool(found) == kept
    sim.grasps.clear()


def test_resting_parts_stay_put():
    sim = Simulation(load_task(WORLDS / "stacked_blocks"))
    before = sim.part_poses()
    sim.step(3000)
    after = sim.part_poses()
    assert max(np.abs(after[n][:3, 3] - before[n][:3, 3]).max() for n in before) < 1e-3


def test_commanded_trajectory_is_tracked_within_0_01_rad():
    sim = Simulation(load_task(WORLDS / "table"))
    start = np.concatenate([home("right"), home("left")])
    swing = np.array([0.5, 0.4, -0.5, 0.6, 1.0, 0.5, 2.0, -0.5, 0.4, 0.5, 0.6, -1.0, 0.5, -2.0])
    result = sim.execute(_timed(ARM_JOINTS, [start, start + swing, start + 0.5 * swing, start]))
    assert result.success, result.message
    assert result.max_tracking_error_rad < 0.01
    assert result.final_error_rad < 0.005
    q = sim.joint_positions()
    assert max(abs(q[name] - value) for name, value in zip(ARM_JOINTS, start)) < 0.005


def test_reset_restores_the_initial_state():
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    start = _state(sim)
    sim.set_arm_positions("right", home("right") + 0.2)
    sim.command_gripper("right", 0.05)
    sim.step(100)
    sim.reset()
    again = _state(sim)
    assert again[0] == 0.0 and again[1] == start[1] and again[3] == start[3]
    assert all(np.allclose(again[2][n], start[2][n]) for n in start[2])


def test_link_poses_agree_with_forward_kinematics():
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    q = home("right") + np.array([0.2, 0.3, -0.4, 0.5, 4.0, 0.2, -3.5])
    sim.set_arm_positions("right", q)
    tool = sim.link_poses()["r_gripper_tool_frame"]
    expected = torso_pose(sim.task) @ ArmKinematics("right").fk(q)
    assert np.abs(tool - expected).max() < 1e-9
    assert abs(sim.joint_positions()["r_forearm_roll_joint"] - q[4]) < 1e-9  # unwrapped past pi


# ----------------------------------------------------------------------------- grasping
def test_grasp_carry_release_puts_a_block_within_5_mm_of_its_goal():
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    part = sim.task.part("block_a")
    (arm,), (tool,) = _grasp(sim, [("right", "block_a", "top_y")], open_gap=0.08)
    goal_tool = part.goal @ part.grasp("top_y").tool_in_part
    lifted, above = translation(0, 0, 0.12) @ tool, translation(0, 0, 0.05) @ goal_tool
    carry = list(_line(tool, lifted)) + list(_line(lifted, above, 20)) + list(_line(above, goal_tool))
    result = sim.execute(arm.move(carry))
    assert result.success, result.message
    assert sim.command_gripper("right", 0.08, SQUEEZE_N).reached_goal
    assert sim.execute(arm.move(_line(goal_tool, goal_tool @ translation(-0.1)))).success
    sim.run_until_settled()
    (report,) = [r for r in sim.evaluate() if r.part == "block_a"]
    assert report.position_error_m < 0.005 and report.success
    assert not report.slipped and not report.fell
    tight = report.position_error_m / 2  # the caller's tolerances judge, not the settings'
    (strict,) = [r for r in sim.evaluate(tight, 1.0) if r.part == "block_a"]
    assert not strict.success and strict.position_error_m == report.position_error_m
    for bad in (float("nan"), -0.01, 0.0, float("inf")):
        with pytest.raises(RequestError, match="position_tolerance_m"):
            sim.evaluate(bad, 0.05)


def test_one_arm_grasp_at_the_end_of_the_long_board_slips(long_board_task):
    sim = Simulation(long_board_task)
    arms, tools = _grasp(sim, [("right", "long_board", "end_right")])
    result = _lift(sim, arms, tools)
    assert not result.success and result.slipped_parts == ("long_board",)
    assert sim.held_parts() == {}
    (report,) = sim.evaluate()
    assert report.slipped and not report.success


def test_two_arm_grasp_of_the_long_board_holds(long_board_task):
    sim = Simulation(long_board_task)
    arms, tools = _grasp(sim, [("right", "long_board", "edge_right"), ("left", "long_board", "edge_left")])
    result = _lift(sim, arms, tools)
    assert result.success, result.message
    assert sim.held_parts() == {"right": "long_board", "left": "long_board"}
    lifted = sim.part_poses()["long_board"][2, 3] - long_board_task.part("long_board").initial[2, 3]
    assert abs(lifted - 0.1) < 0.005
    assert max(g.utilisation for g in sim.grasps.values()) < 0.5


def test_grasp_capacity_numbers():
    pads = Patch(np.zeros(3), lx=0.04, lz=0.02, closed_gap=0.02)
    cap = Capacity.of(50.0, 1.0, pads)
    assert cap.force == pytest.approx(100.0)
    assert cap.tilt_x == pytest.approx(1.0) and cap.tilt_z == pytest.approx(2.0)
    board_end_torque = 1.344 * 9.81 * 0.36  # long board weight about the end_right grasp
    assert cap.utilisation((0, 13.2, 0, board_end_torque, 0, 0)) > 4.0
    assert cap.utilisation((0, 7.3, 0, 0, 0, 0.74 * 9.81 * 0.11)) < 0.5  # table top, front edge


# ----------------------------------------------------------------------------- bad requests
def _good(sim):
    names = robot_model.arm_joint_names("right")
    q0 = sim.robot.hold[:7]
    return names, np.array([0.0, 1.0]), np.vstack([q0, q0 + 0.1])


def _bad_trajectories(sim):
    names, times, q = _good(sim)
    nan = q.copy()
    nan[1, 3] = np.nan
    beyond = q.copy()
    beyond[1, 3] = 0.5  # elbow flex soft upper limit is -0.15
    far = q + 0.5
    return {
        "unknown joint": ((*names[:-1], "r_wrist_twist_joint"), times, q),
        "NaN": (names, times, nan),
        "beyond limits": (names, times, beyond),
        "times not increasing": (names, np.array([0.0, 0.0]), q),
        "wrong shape": (names, times, q[:, :5]),
        "start away from the current state": (names, times, far),
        "moving torso": (("torso_lift_joint",), times, np.array([[0.2], [0.25]])),
    }


BAD_CASES = (
    "unknown joint",
    "NaN",
    "beyond limits",
    "times not increasing",
    "wrong shape",
    "start away from the current state",
    "moving torso",
)


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_trajectories_raise_and_leave_the_world_alone(case):
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    names, times, q = _bad_trajectories(sim)[case]
    before = _state(sim)
    with pytest.raises(AssemblyError) as info:
        sim.execute(timing.JointTrajectory(tuple(names), times, q, np.zeros_like(q), np.zeros_like(q)))
    assert "trajectory" in str(info.value) and "\n" not in str(info.value)
    after = _state(sim)
    assert after[0] == before[0] and after[1] == before[1] and after[3] == before[3]
    assert all(np.array_equal(after[2][n], before[2][n]) for n in before[2])


@pytest.mark.parametrize(
    "position, effort", [(0.2, 50.0), (-0.01, 50.0), (float("nan"), 50.0), (0.05, float("inf"))]
)
def test_bad_gripper_commands_raise(position, effort):
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    before = _state(sim)
    with pytest.raises(AssemblyError):
        sim.command_gripper("right", position, effort)
    assert _state(sim)[0] == before[0]


def test_teleport_beyond_limits_raises():
    sim = Simulation(load_task(WORLDS / "three_blocks"))
    q = home("right")
    q[3] = 0.3
    with pytest.raises(AssemblyError):
        sim.set_arm_positions("right", q)
