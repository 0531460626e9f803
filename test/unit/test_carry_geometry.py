"""Pick, drive, place on the tall shelf: the carry height and the place station's yaw (issue 16)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from conftest import WORLDS
from scipy.spatial.transform import Rotation

from pr2_assembly import task_planning
from pr2_assembly.base_planning import carry, carry_height, place_stations, placement
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot.base import planar_pose


@pytest.fixture(scope="module")
def shelf():
    """The tall shelf, its first step (a 1.24 m side lying along the table) and the start poses."""
    task = load_task(WORLDS / "tall_shelf")
    step = task_planning.plan(task).steps[0]
    return task, step, {p.name: p.initial for p in task.parts}


def _world_vertices(part, pose: np.ndarray) -> np.ndarray:
    return (pose[:3, :3] @ part.mesh.vertices.T).T + pose[:3, 3]


def test_the_radius_is_measured_as_the_part_lies():
    side = trimesh.creation.box(extents=(0.02, 0.16, 1.24))  # thin in its own x-y plane
    lying = np.eye(4)
    lying[:3, :3] = Rotation.from_euler("x", 90.0, degrees=True).as_matrix()
    assert carry_height.horizontal_radius(side, np.eye(4)) == pytest.approx(math.hypot(0.01, 0.08))
    assert carry_height.horizontal_radius(side, lying) == pytest.approx(math.hypot(0.01, 0.62))
    turned = planar_pose(0.0, 0.0, 1.0) @ lying  # yaw does not change it
    assert carry_height.horizontal_radius(side, turned) == pytest.approx(math.hypot(0.01, 0.62))


def test_a_long_side_is_carried_above_the_board_beside_its_target(shelf):
    task, step, poses = shelf
    side = task.part(step.part)
    pose = carry_height.carry_pose(task, poses, step)
    lowest = _world_vertices(side, pose)[:, 2].min()
    at_target = _world_vertices(side, step.target)
    lower, upper = at_target[:, :2].min(axis=0), at_target[:, :2].max(axis=0)
    tops = []
    for other in task.parts:
        if other.name == step.part:
            continue
        points = _world_vertices(other, poses[other.name])
        if np.all(points[:, :2].min(axis=0) < upper) and np.all(points[:, :2].max(axis=0) > lower):
            tops.append(points[:, 2].max())  # stands under the side's footprint at its target
    assert tops, "the bottom board stands beside the side's target"
    assert lowest >= max(tops) + carry_height.CARRY_LIFT_M - 1e-3


def _turn(station: RobotSetup, part_in_base: np.ndarray, target: np.ndarray) -> float:
    """Angle (rad) between the held part's rotation at ``station`` and the target's."""
    carried = station.base_pose[:3, :3] @ part_in_base[:3, :3]
    return Rotation.from_matrix(carried.T @ target[:3, :3]).magnitude()


def test_the_first_place_station_keeps_the_held_sides_rotation_in_the_base(shelf):
    task, step, poses = shelf
    pick = RobotSetup(planar_pose(0.0, 1.7, 0.6), 0.2)  # turned away from facing the table
    part_in_base = invert(pick.base_pose) @ carry_height.carry_pose(task, poses, step)
    stations = place_stations.place_candidates(task, step, part_in_base, pick)
    assert _turn(stations[0], part_in_base, step.target) < 1e-6
    assert stations[0].base_pose[:3, :3] == pytest.approx(pick.base_pose[:3, :3])  # start, target alike
    turns = [_turn(s, part_in_base, step.target) for s in stations[:40]]
    assert turns == pytest.approx(
        [place_stations.arm_turn(s, part_in_base, step.target) for s in stations[:40]]
    )


def test_the_kept_yaw_is_the_best_yaw():
    rng = np.random.default_rng(3)
    for _ in range(20):
        part_in_base, target = np.eye(4), np.eye(4)
        part_in_base[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        target[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        yaws = np.linspace(-math.pi, math.pi, 3601)
        turns = [
            place_stations.arm_turn(RobotSetup(planar_pose(0, 0, y), 0.2), part_in_base, target) for y in yaws
        ]
        kept = RobotSetup(planar_pose(0, 0, place_stations.kept_yaw(part_in_base, target)), 0.2)
        best = place_stations.arm_turn(kept, part_in_base, target)
        assert best <= min(turns) + 1e-6


def test_the_pick_half_keeps_the_part_in_hand_so_no_retreat_is_asked_at_the_carry_pose(shelf):
    task, step, poses = shelf
    pose = carry_height.carry_pose(task, poses, step)
    pick_half = carry.halves(step, pose, pose)[0]
    station = RobotSetup(planar_pose(-0.0125, 1.3175, 0.0), 0.2)  # seed 0's pick station
    kept = placement.StepReach(task, pick_half, True, poses, kept=True)
    assert kept.match(task, station, None, True, "left/front_edge") is not None  # the listed grasp
    released = placement.StepReach(task, pick_half, True, poses)  # as if let go up there
    assert released.match(task, station, None, True, "left/front_edge") is None


def test_a_part_is_carried_last_over_what_lies_between_its_start_and_its_target():
    """:func:`carry_height.swept_carry_pose`: a neighbour raised between a leg's start table and its
    target table, out of the target's reach of :func:`carry_height.carry_pose`, is cleared by it; it
    never repeats :func:`carry_height.carry_pose`'s height (None when it would be no higher)."""
    task = load_task(WORLDS / "two_tables")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    other = next(p for p in task.parts if p.name != step.part)
    between = poses[other.name].copy()
    between[:2, 3] = 0.5 * (step.start[:2, 3] + step.target[:2, 3])  # 1.15 m from either end
    between[2, 3] += 0.3
    raised = dict(poses, **{other.name: between})
    top = _world_vertices(other, between)[:, 2].max()
    usual = carry_height.carry_pose(task, raised, step)
    assert _world_vertices(task.part(step.part), usual)[:, 2].min() < top  # it would sweep into it
    swept = carry_height.swept_carry_pose(task, raised, step)
    assert swept is not None and np.allclose(swept[:2], step.start[:2])  # straight above the start
    assert _world_vertices(task.part(step.part), swept)[:, 2].min() >= top + carry_height.CARRY_LIFT_M - 5e-3
    assert (
        carry_height.swept_carry_pose(task, poses, step) is None
        or carry_height.carry_pose(task, poses, step)[2, 3]
        < (carry_height.swept_carry_pose(task, poses, step)[2, 3])
    )
