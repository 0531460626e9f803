"""Base planning: no move within reach, a station and a clear timed drive beyond it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import FIXED_BASE_WORLD_NAMES, WORLDS

from pr2_assembly import base_planning, task_planning
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.robot.base import BASE_LIMITS, planar_pose


@pytest.fixture(scope="module")
def three_blocks():
    task = load_task(WORLDS / "three_blocks")
    return task, task_planning.plan(task).steps


@pytest.mark.parametrize("name", FIXED_BASE_WORLD_NAMES)
def test_a_task_within_reach_plans_no_base_move(name):
    task = load_task(WORLDS / name)
    steps = task_planning.plan(task).steps
    plan = base_planning.plan(task, steps)
    assert plan.success, plan.message
    assert plan.moves == ()
    assert all(s is task.robot for s in plan.stations)
    assert 0.0 < plan.min_clearance_m < 1.0  # the start station stands clear of the table


def test_a_robot_out_of_reach_drives_to_a_station_that_reaches(three_blocks):
    task, steps = three_blocks
    far = replace(task, robot=RobotSetup(planar_pose(-0.6, 0.3, 0.4), 0.2))
    assert not base_planning.reaches(far, far.robot, steps[0])
    plan = base_planning.plan(far, steps, seed=3)
    assert plan.success, plan.message
    assert len(plan.moves) == 1 and plan.moves[0].step == 0  # one station serves the whole tower
    station = plan.stations[0]
    assert all(base_planning.reaches(far, station, step) for step in steps)
    assert plan.min_clearance_m > 0.0
    drive = plan.moves[0].trajectory
    assert np.allclose(drive.positions[0], plan.moves[0].start)
    assert np.allclose(drive.positions[-1, :2], plan.moves[0].end[:2])
    assert math.isclose(
        math.remainder(drive.positions[-1, 2] - plan.moves[0].end[2], 2 * math.pi), 0, abs_tol=1e-9
    )


def test_drive_timing_stays_within_the_base_controller_limits():
    path = np.array([[0.0, 0.0, 0.0], [1.2, 0.0, 0.0], [1.2, 0.5, 1.5], [1.2, 0.5, -2.0]])
    drive = base_planning.time_parameterize(path)
    dt = np.diff(drive.times)
    assert np.all(dt > 0)
    speed = np.linalg.norm(drive.velocities[:, :2], axis=1)
    assert speed.max() <= BASE_LIMITS.linear_velocity + 1e-9
    assert np.abs(drive.velocities[:, 2]).max() <= BASE_LIMITS.angular_velocity + 1e-9
    accel = np.diff(drive.velocities, axis=0) / dt[:, None]
    assert np.linalg.norm(accel[:, :2], axis=1).max() <= BASE_LIMITS.linear_acceleration * 1.05
    assert np.abs(accel[:, 2]).max() <= BASE_LIMITS.angular_acceleration * 1.05
    # every sample lies on the straight edges: the path's corners are hit and the yaw is continuous
    for corner in path[1:3]:
        assert np.min(np.linalg.norm(drive.positions - corner, axis=1)) < 1e-9
    assert np.allclose(drive.velocities[-1], 0.0) and np.abs(np.diff(drive.positions[:, 2])).max() < 0.2


def test_a_place_beyond_every_station_fails_naming_the_step(three_blocks):
    task, steps = three_blocks
    target = steps[0].target.copy()
    target[2, 3] += 2.0  # 2.6 m up: beyond the arms from any base pose, even picked and driven
    plan = base_planning.plan(task, [replace(steps[0], target=target)])
    assert not plan.success and plan.failed_part == "block_a"
    assert plan.message.startswith("step 1 block_a: no single station reaches the pick and the place")
    assert "no place station reaches block_a's target" in plan.message and "\n" not in plan.message


def test_the_wide_table_needs_base_moves_and_each_station_reaches_its_steps():
    task = load_task(WORLDS / "wide_table")
    steps = task_planning.plan(task).steps[:4]  # a far leg of each table, twice
    assert not all(base_planning.reaches(task, task.robot, s) for s in steps)  # beyond a fixed base
    plan = base_planning.plan(task, steps)
    assert plan.success, plan.message
    assert len(plan.moves) >= 2 and plan.min_clearance_m > 0.03
    for step, station in zip(steps, plan.stations):
        assert base_planning.reaches(task, station, step)
    surface = task.surfaces[0]
    table = next(o for o in task.obstacles if o.name == "work_table")
    top = table.mesh.bounds + table.pose[:3, 3]
    assert np.all(top[0, :2] <= np.add(surface.lower, 1e-3)) and np.all(
        np.subtract(surface.upper, 1e-3) <= top[1, :2]
    )
    assert all(task.surface_at(p.initial[:3, 3]) == surface.name for p in task.parts)  # every part
    for move in plan.moves:  # stations stand squarely in front of the table, off its top
        assert move.end[2] == pytest.approx(0.0) and move.end[0] < surface.lower[0]
