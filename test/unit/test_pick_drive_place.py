"""Pick, drive, place: a step split at a carry pose, the part held in the robot body while driving."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly import arm_planning, base_planning, object_planning, task_planning
from pr2_assembly.arm_planning import MAX_CARRY_UTILISATION
from pr2_assembly.base_planning import carry, carry_height, placement
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.collision import CollisionWorld
from pr2_assembly.model.geometry import invert
from pr2_assembly.pipeline import stations
from pr2_assembly.robot.base import BASE_LIMITS, planar_pose
from pr2_assembly.robot.robot_model import arm_joint_names, home


@pytest.fixture(scope="module")
def two_tables():
    """The world, its steps and the base plan of its first step (a leg from the side table)."""
    task = load_task(WORLDS / "two_tables")
    steps = task_planning.plan(task).steps
    return task, steps, base_planning.plan(task, steps[:1], seed=1)


def _box_world(size, xyz) -> CollisionWorld:
    world = CollisionWorld()
    pose = np.eye(4)
    pose[:3, 3] = xyz
    world.add("box", trimesh.creation.box(extents=size), pose)
    return world


def test_the_held_part_is_part_of_the_robot_body():
    part = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    in_base = np.eye(4)
    in_base[:3, 3] = (0.9, 0.0, 0.9)  # in front of the base, out of the tucked arms' way
    world = _box_world((0.1, 0.1, 0.1), (0.9, 0.0, 1.05))  # 0.05 m above the held part
    empty = base_planning.RobotBody(0.2)
    holding = base_planning.RobotBody(0.2, held=(part, in_base))
    assert empty.set_pose(np.eye(4)).clearance(world) > 0.2
    assert holding.set_pose(np.eye(4)).clearance(world) == pytest.approx(0.05, abs=1e-3)
    assert holding.set_pose(planar_pose(0.0, 0.0, 0.0) @ _lift(0.0)).collides(world) is False
    world.set_pose("box", _at(0.9, 0.0, 0.95))
    assert holding.collides(world) and not empty.collides(world)


def _at(x, y, z) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = x, y, z
    return pose


def _lift(z: float) -> np.ndarray:
    return _at(0.0, 0.0, z)


def test_top_near_finds_the_highest_point_over_a_square():
    world = _box_world((0.2, 0.2, 0.4), (1.0, 0.0, 0.2))  # top at 0.4 m
    assert carry_height.top_near(world, (1.0, 0.0), 0.05) == pytest.approx(0.4, abs=0.005)
    assert carry_height.top_near(world, (1.2, 0.0), 0.15) == pytest.approx(0.4, abs=0.005)  # overlaps an edge
    assert carry_height.top_near(world, (1.5, 0.0), 0.1) == 0.0


def test_the_carry_pose_rises_above_the_start_and_the_targets_neighbours(two_tables):
    task, steps, _ = two_tables
    step, poses = steps[0], {p.name: p.initial for p in task.parts}
    pose = carry_height.carry_pose(task, poses, step)
    assert np.allclose(pose[:3, :3], step.start[:3, :3]) and np.allclose(pose[:2, 3], step.start[:2, 3])
    part = task.part(step.part)
    bottom = pose[2, 3] + (pose[:3, :3] @ part.mesh.vertices.T)[2].min()
    pedestal_top = 0.6 + 0.05
    assert bottom >= pedestal_top + carry_height.CARRY_LIFT_M - 1e-3
    world = placement.base_world(task, poses)
    world.remove(step.part)
    assert not world.collides(_body(part, pose))


def _body(part, pose):
    from pr2_assembly.model.collision import CollisionBody

    return CollisionBody(part.mesh, pose)


def test_a_step_beyond_one_station_is_picked_driven_and_placed(two_tables):
    _, steps, plan = two_tables
    assert plan.success, plan.message
    assert len(plan.steps) == 2 and [s.part for s in plan.steps] == [steps[0].part] * 2
    pick, place = plan.steps
    assert np.allclose(pick.start, steps[0].start) and np.allclose(place.target, steps[0].target)
    held_move = plan.move_before(1)
    held = held_move.held
    assert held is not None and held.part == steps[0].part
    # the part rides in base_footprint: where the pick leaves it at the pick station is where
    # the place half starts at the place station
    s1, s2 = plan.stations
    assert np.allclose(invert(s1.base_pose) @ pick.target, held.part_in_base, atol=1e-9)
    assert np.allclose(s2.base_pose @ held.part_in_base, place.start, atol=1e-9)
    assert s1.torso_height == s2.torso_height  # the torso does not move under the held part
    assert np.linalg.norm(s1.base_pose[:2, 3] - s2.base_pose[:2, 3]) > 1.0  # a real drive
    assert held_move.min_clearance_m > 0.0 and plan.min_clearance_m > 0.0
    assert held.load <= MAX_CARRY_UTILISATION
    drive = held_move.trajectory
    assert np.allclose(drive.positions[0], held_move.start) and np.allclose(
        drive.positions[-1, :2], held_move.end[:2]
    )
    speed = np.linalg.norm(drive.velocities[:, :2], axis=1)
    assert speed.max() <= BASE_LIMITS.linear_velocity + 1e-9


def test_a_drive_that_would_overload_the_grasp_is_slowed_down(two_tables):
    task, _, plan = two_tables
    move = plan.move_before(1)
    part = task.part(move.held.part)
    path, torso = move.trajectory.waypoints, move.torso_start_m
    full = base_planning.time_parameterize(path, BASE_LIMITS, carry.LOAD_SAMPLE_S)
    crawl = base_planning.time_parameterize(path, BASE_LIMITS.scaled(0.05, 0.0025), carry.LOAD_SAMPLE_S)
    moving, still = (carry.drive_load(part, move.held, torso, d) for d in (full, crawl))
    assert moving > still > 0.0  # the base's accelerations load the grasp on top of gravity
    # a part heavy enough that the full accelerations overload the grasp but gravity does not
    heavy = replace(part, mass=part.mass * MAX_CARRY_UTILISATION / (0.5 * (moving + still)))
    assert carry.drive_load(heavy, move.held, torso, full) > MAX_CARRY_UTILISATION
    found = carry.timed_holding(heavy, move.held, torso, path)
    assert found is not None
    slowed, load = found
    assert load <= MAX_CARRY_UTILISATION and slowed.duration_s > full.duration_s
    accel = np.diff(slowed.velocities[:, :2], axis=0) / np.diff(slowed.times)[:, None]
    assert np.linalg.norm(accel, axis=1).max() <= 0.5 * BASE_LIMITS.linear_acceleration * 1.01


def _pick_and_replan(task, plan, seed: int):
    """The pick half arm-planned holding, and the base plan re-planned for how it holds (as the
    pipeline does); None when this seed's pick has no motion or its grasp no place."""
    first = stations._task_at(task, plan, list(plan.steps), 0, 1)
    paths = object_planning.plan(first, list(plan.steps[:1]), seed=seed).paths
    pick = arm_planning.plan(first, list(plan.steps[:1]), paths, seed=seed, hold_last=True)
    if not pick.success:
        return None
    motion = pick.motions[0]
    side = motion.arms[0]
    held_q = np.array([pick.final_positions[n] for n in arm_joint_names(side)])
    label = f"{side}/{motion.grasps[0].name}"
    held = replace(
        plan.move_before(1).held, grasps={side: motion.grasps[0]}, label=label, arms={side: held_q}
    )
    others = {p.name: p.initial for p in task.parts if p.name != held.part}
    again = base_planning.replan_held(task, plan, 1, held, others, seed, 5.0)
    return None if again is None else (pick, held, again)


def test_the_arm_plans_the_pick_holding_and_the_place_from_the_held_grasp(two_tables):
    task, _, plan = two_tables
    found = next(filter(None, (_pick_and_replan(task, plan, seed) for seed in (1, 2, 3, 4))), None)
    if found is None:
        pytest.skip("no seed of 1-4 picks in a grasp that has a place station")
    pick, held, plan = found
    motion = pick.motions[0]
    assert motion.segments[-1].kind == "carry" and "release" not in [s.kind for s in motion.segments]
    (side,) = motion.arms
    assert np.abs(held.arms[side] - home(side)).max() > 0.1  # the holding arm stays where the carry ended
    assert plan.move_before(1).held.label == held.label
    assert np.allclose(plan.stations[1].base_pose @ held.part_in_base, plan.steps[1].start)
    second = stations._task_at(task, plan, list(plan.steps), 1, 2)
    paths = object_planning.plan(second, list(plan.steps[1:]), seed=1).paths
    place = arm_planning.plan(
        second, list(plan.steps[1:]), paths, seed=1, held=held.grasps, start_q=pick.final_positions
    )
    assert place.success, place.message
    kinds = [s.kind for s in place.motions[0].segments]
    assert kinds[:3] == ["carry", "release", "retreat"]  # no move, approach or closing
    carry_start = place.motions[0].segments[0].trajectory.positions[0]
    assert np.allclose(carry_start[:7], held.arms[side], atol=1e-6)


def test_a_robot_that_does_not_hold_the_part_where_the_path_starts_is_refused(two_tables):
    task, _, plan = two_tables
    second = stations._task_at(task, plan, list(plan.steps), 1, 2)
    paths = object_planning.plan(second, list(plan.steps[1:]), seed=1).paths
    grasp = second.part(plan.steps[1].part).grasps[0]
    result = arm_planning.plan(second, list(plan.steps[1:]), paths, seed=1, held={grasp.arm: grasp})
    assert not result.success and "from where the held part's path starts" in result.message


def test_no_single_station_reaches_a_two_table_step():
    task = load_task(WORLDS / "two_tables")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    assert placement.choose_station(task, [step], 0, task.robot, poses) is None
    near_pick = RobotSetup(planar_pose(0.0, -2.0, 0.0), 0.2)
    assert not base_planning.reaches(task, near_pick, step)
    assert math.isfinite(carry_height.carry_pose(task, poses, step)[2, 3])
