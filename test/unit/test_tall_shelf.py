"""``tall_shelf``: bench task's 10-board shelf lying on its back along a long table (issue 16)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS
from scipy.spatial.transform import Rotation

from pr2_assembly import base_planning, task_planning
from pr2_assembly.arm_planning import grasp_load
from pr2_assembly.base_planning.step_reach import ARM_LENGTH_M
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.geometry import invert, pose_from_xyzrpy
from pr2_assembly.robot.base import planar_pose
from pr2_assembly.scenes import bookshelf
from pr2_assembly.simulation import Simulation

SETTLE_S = 1.0
OFFSETS_Y = (0.0, -0.15, 0.15, -0.3, 0.3)
"""Stations squarely in front of the table (x = -0.03 m, facing +x) beside a goal (m along y)."""


@pytest.fixture(scope="module")
def task():
    return load_task(WORLDS / "tall_shelf")


@pytest.fixture(scope="module")
def steps(task):
    plan = task_planning.plan(task)
    assert plan.success, plan.message
    return plan.steps


def test_it_is_bench_tasks_ten_board_shelf_turned_onto_its_back(task):
    upright = bookshelf(n_shelves=10)
    goals = {p["name"]: pose_from_xyzrpy(p["goal"]) for p in upright.parts}
    meshes = {p["name"]: upright.meshes[Path(p["mesh"]).stem] for p in upright.parts}
    assert sorted(goals) == sorted(p.name for p in task.parts)
    assert sum(n.startswith("shelf_") for n in goals) == 10
    turn = task.part("bottom").goal @ invert(goals["bottom"])  # one rigid motion for every part
    for part in task.parts:
        assert np.allclose(turn @ goals[part.name], part.goal, atol=1e-6), part.name
        assert np.allclose(meshes[part.name].bounds, part.mesh.bounds, atol=1e-6), part.name  # same boards
        assert meshes[part.name].volume == pytest.approx(part.mesh.volume, rel=1e-6)
    assert turn[:3, :3] @ [0, 0, 1] == pytest.approx([0, -1, 0], abs=1e-6)  # its height runs along the table
    assert turn[:3, :3] @ [1, 0, 0] == pytest.approx([0, 0, -1], abs=1e-6)  # its front faces up
    top = task.part("top").goal
    assert top[2, 3] < 0.7 and goals["top"][2, 3] > 1.8  # lying, the top goes on at 0.68 m, not 1.84


def test_every_part_is_held_by_its_fit_and_its_fasteners(task):
    pairs = {frozenset(c.parts) for c in task.contacts.connections}
    for name in (p.name for p in task.parts if p.name.startswith("shelf_") or p.name == "top"):
        assert {frozenset((name, "side_left")), frozenset((name, "side_right"))} <= pairs
    assert {frozenset(("side_left", "bottom")), frozenset(("side_right", "bottom"))} <= pairs
    assert task.part("bottom").initial.tolist() == task.part("bottom").goal.tolist()


def test_the_parts_rest_where_they_start(task):
    sim = Simulation(task)
    before = sim.part_poses()
    sim.step(round(SETTLE_S / sim.settings.step_s))
    after = sim.part_poses()
    for name, start in before.items():
        moved = np.linalg.norm(after[name][:3, 3] - start[:3, 3])
        assert moved < 0.001, f"{name} moved {moved * 1000:.2f} mm while settling"
        assert np.allclose(after[name][:3, :3], start[:3, :3], atol=0.005), name


def _goal_only(step):
    """The step as if the part were already lifted from its goal: only the insertion counts."""
    return replace(step, start=step.target, depart=-step.approach)


def test_every_goal_is_reached_from_a_station_in_front_of_the_table(task, steps):
    for step in steps:
        y = step.target[1, 3]
        stations = [RobotSetup(planar_pose(-0.03, y + dy, 0.0), 0.2) for dy in OFFSETS_Y]
        assert any(base_planning.reaches(task, s, _goal_only(step)) for s in stations), step.part


def test_no_single_base_pose_reaches_the_whole_shelf(task, steps):
    assert not all(base_planning.reaches(task, task.robot, s) for s in steps)  # beyond the start
    # the grasps farthest apart along the table are farther apart than two stretched arms plus
    # the shoulders' spacing: no base pose reaches both, whatever its yaw or torso height
    grasps = [p.initial @ g.tool_in_part for p in task.parts for g in p.grasps]
    ys = [g[1, 3] for g in grasps]
    assert max(ys) - min(ys) > 2 * ARM_LENGTH_M + 2 * 0.188


def _turned(tool: np.ndarray, angle: float, seconds: float):
    """Sample times (M,) and tool poses (M, 4, 4) turning ``tool`` by ``angle`` rad about the
    world vertical in ``seconds`` (a cosine ramp: at rest at both ends)."""
    times = np.arange(0.0, seconds + 1e-9, 0.01)
    yaws = angle * (1.0 - np.cos(np.pi * times / seconds)) / 2.0
    poses = np.repeat(tool[None], len(times), axis=0)
    poses[:, :3, :3] = Rotation.from_euler("z", yaws).as_matrix() @ tool[:3, :3]
    return times, poses


def test_turning_a_side_in_hand_loads_the_pads_by_its_inertia(task):
    # a 1.24 m, 1.8 kg side held at its middle: turning it about the vertical takes a torque of
    # I alpha (0.23 kg m^2 about that axis) that the pads resist only by tilt (F L_z = 1 N m)
    side = task.part("side_left")
    grasp = side.grasps[0]
    tool = side.initial @ grasp.tool_in_part
    still = grasp_load.carry_utilisation(side, grasp, *_turned(tool, 0.0, 1.0))
    assert still == pytest.approx(grasp_load.grasp_utilisation(side, grasp), rel=1e-6)
    inertia = side.mass * grasp_load.unit_inertia(side.mesh)
    assert inertia[0, 0] == pytest.approx(side.mass * 1.235**2 / 12, rel=0.05)  # part x: the vertical
    slow = grasp_load.carry_utilisation(side, grasp, *_turned(tool, 0.3, 1.0))
    fast = grasp_load.carry_utilisation(side, grasp, *_turned(tool, 0.3, 0.4))
    assert still < slow < fast and fast > 1.0  # turned in 0.4 s it would slip
