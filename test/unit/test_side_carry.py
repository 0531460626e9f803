"""Pick, drive, place of a part slid in from the side: carried low, placed from behind its
insertion line, leaving the carry pose down when up is out of reach (issue 28 item 4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS
from scipy.spatial.transform import Rotation

from pr2_assembly import task_planning
from pr2_assembly.base_planning import carry, carry_height, place_stations, placement
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.model.geometry import invert
from pr2_assembly.robot.base import planar_pose


def _steps(world: str):
    task = load_task(WORLDS / world)
    return task, list(task_planning.plan(task).steps)


@pytest.fixture(scope="module")
def bookshelf():
    """worlds/bookshelf and its first board's step (slid in along +x between the sides, under the top)."""
    task, steps = _steps("bookshelf")
    k = next(i for i, s in enumerate(steps) if s.part == "shelf_1")
    poses = {p.name: p.initial for p in task.parts}
    poses.update({s.part: s.target for s in steps[:k]})
    return task, steps[k], poses


def _lowest(part, pose: np.ndarray) -> float:
    return float(((pose[:3, :3] @ part.mesh.vertices.T)[2] + pose[2, 3]).min())


def test_a_board_slid_in_from_the_side_is_also_carried_low(bookshelf):
    task, step, poses = bookshelf
    part = task.part(step.part)
    assert step.approach == pytest.approx([1.0, 0.0, 0.0])
    high = carry_height.carry_pose(task, poses, step)
    lows = carry_height.lower_carry_poses(task, poses, step)
    assert lows, "the bookcase stands over the board's target: lower poses are offered"
    heights = [high[2, 3], *(p[2, 3] for p in lows)]
    assert heights == sorted(heights, reverse=True) and len(set(heights)) == len(heights)
    world = placement.base_world(task, poses)
    world.remove(step.part)
    start_low = _lowest(part, step.start)
    for pose in lows:
        assert pose[:3, :3] == pytest.approx(step.start[:3, :3])  # straight above the start
        assert pose[:2, 3] == pytest.approx(step.start[:2, 3])
        assert _lowest(part, pose) >= start_low + carry_height.CARRY_LIFT_M - 1e-6
        assert not world.collides(CollisionBody(part.mesh, pose, carry_height.CARRY_LIFT_M / 2))
    assert _lowest(part, lows[-1]) < _lowest(part, step.target)  # under the slot: taken up by the place half


@pytest.fixture(scope="module")
def tall_side():
    """worlds/tall_shelf's first step: a 1.24 m side lowered onto the bottom board beside it."""
    task, steps = _steps("tall_shelf")
    return task, steps[0], {p.name: p.initial for p in task.parts}


def test_a_side_lowered_onto_the_board_beside_it_is_offered_only_a_carry_off_its_start(tall_side):
    task, step, poses = tall_side
    part = task.part(step.part)
    assert step.approach[2] == pytest.approx(-1.0)
    (low,) = carry_height.lower_carry_poses(task, poses, step)  # the board is under its footprint
    assert _lowest(part, low) == pytest.approx(
        _lowest(part, step.start) + carry_height.CARRY_LIFT_M, abs=0.021
    )
    assert low[2, 3] < carry_height.carry_pose(task, poses, step)[2, 3]
    assert place_stations.behind(step) == ()


def test_a_part_lowered_from_above_clears_only_what_stands_by_its_footprint(tall_side):
    task, step, poses = tall_side
    part = task.part(step.part)
    at_target = (step.target[:3, :3] @ part.mesh.vertices.T).T + step.target[:3, 3]
    lower, upper = at_target[:, :2].min(axis=0), at_target[:, :2].max(axis=0)
    tall = np.eye(4)  # a board standing on its end 10 cm beyond NEAR_M of the footprint's x side
    tall[:3, :3] = Rotation.from_euler("x", 90.0, degrees=True).as_matrix()
    tall[:3, 3] = upper[0] + carry_height.NEAR_M + 0.1, step.target[1, 3], 0.85
    other = "shelf_1"
    moved = dict(poses, **{other: tall})
    high = carry_height.carry_pose(task, moved, step)
    low, off_start = carry_height.lower_carry_poses(task, moved, step)
    world = placement.base_world(task, moved)
    world.remove(step.part)
    near = carry_height.top_over(world, lower - carry_height.NEAR_M, upper + carry_height.NEAR_M)
    assert near < carry_height.top_near(world, step.target[:2, 3], 0.5)  # the neighbour is not by it
    assert _lowest(part, low) >= max(near, _lowest(part, step.start)) + carry_height.CARRY_LIFT_M - 1e-6
    assert off_start[2, 3] < low[2, 3] < high[2, 3]


def test_place_stations_behind_a_side_insertion_come_after_the_others(bookshelf, monkeypatch):
    task, step, poses = bookshelf
    pick = RobotSetup(planar_pose(-0.1, 0.6, 0.0), 0.2)
    part_in_base = invert(pick.base_pose) @ carry_height.lower_carry_poses(task, poses, step)[-1]
    stations = place_stations.place_candidates(task, step, part_in_base, pick)
    assert np.array(place_stations.behind(step)) == pytest.approx(
        np.array([(-d, 0.0) for d in place_stations.BEHIND_M])
    )
    behind = place_stations.BEHIND_M
    monkeypatch.setattr(place_stations, "BEHIND_M", ())  # where place_candidates reads it
    before = place_stations.place_candidates(task, step, part_in_base, pick)
    assert len(stations) > len(before)
    for new, old in zip(stations, before):  # the stations tried before, in their order
        assert new.base_pose == pytest.approx(old.base_pose)
    held = np.array([(s.base_pose @ part_in_base)[:2, 3] for s in stations[len(before) :]])
    offsets = np.round(held - step.target[:2, 3], 6)
    assert {tuple(o) for o in offsets} == {(-d, 0.0) for d in behind}


def test_the_place_half_leaves_down_only_when_up_is_out_of_reach(bookshelf, monkeypatch):
    task, step, poses = bookshelf
    asked = []

    def match(reach, *_args, up_reaches):
        asked.append(tuple(reach.step.depart))
        return ("carrier", None, None) if up_reaches or reach.step.depart[2] < 0 else None

    place, at_place = RobotSetup(planar_pose(0.0, 0.0, 0.0), 0.2), step.start
    for up_reaches, expected in ((True, carry.UP), (False, -carry.UP)):
        asked.clear()
        monkeypatch.setattr(
            placement.StepReach, "match", lambda r, *a, u=up_reaches: match(r, *a, up_reaches=u)
        )
        depart = carry._place_depart(task, step, "left/g0", place, at_place, poses)
        assert depart == pytest.approx(expected)
        assert asked[0] == pytest.approx(tuple(carry.UP))  # up is always asked first
    pick_half, place_half = carry.halves(step, at_place, at_place, -carry.UP)
    assert place_half.depart == pytest.approx(-carry.UP) and pick_half.approach == pytest.approx(carry.UP)
    monkeypatch.setattr(placement.StepReach, "match", lambda *_a: None)
    assert carry._place_depart(task, step, "left/g0", place, at_place, poses) is None
