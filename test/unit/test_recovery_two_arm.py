"""A two-arm re-grasp of a fallen board (issue 26, :mod:`pr2_assembly.pipeline.two_arm_regrasp`):
the real state ``bench recover``'s kit_chair seed 4 drop@2 left, the seat dropped from the
hand onto the table beside the frames, 271 mm and 20 deg off its goal."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.arm_planning import candidates, scene_clearance
from pr2_assembly.arm_planning.grasp_load import pair_can_hold
from pr2_assembly.model import load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.pipeline import regrasp, stations
from pr2_assembly.pipeline import two_arm_regrasp as two

STATE = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())[
    "kit_chair drop@2 seed 4"
]


def _dropped_seat():
    """(the recovery's task, its parts where they lie; where the seat lies; its goal)."""
    task = load_task(WORLDS / STATE["world"])
    poses = {k: np.array(v) for k, v in STATE["poses"].items()}
    return stations.station_task(task, task.robot, poses), poses["seat"], task.part("seat").goal


@pytest.fixture(scope="module")
def dropped():
    """(task, where the seat lies, its goal, its two-arm pairs from there to the goal)."""
    current, lying, goal = _dropped_seat()
    return current, lying, goal, two.hold_pairs(current, "seat", (lying, goal), seed=0)


def test_the_dropped_seat_gets_pairs_both_arms_reach_where_it_lies_and_at_its_goal(dropped):
    current, lying, goal, pairs = dropped
    assert 0 < len(pairs) <= two.MAX_PAIRS
    world = regrasp.scene_world(current, "seat")
    seat = current.part("seat")
    for right, left in pairs:
        assert two.arm_reaches(current, right, (lying, goal), "right")
        assert two.arm_reaches(current, left, (lying, goal), "left")
        tr, tl = lying @ right.tool_in_part, lying @ left.tool_in_part
        assert tr[1, 3] < tl[1, 3] and np.linalg.norm(tr[:3, 3] - tl[:3, 3]) >= regrasp.PAIR_SPAN_M
        for grasp in (right, left):  # open, padded grippers clear of the table and the frames
            assert not scene_clearance(world, "seat", grasp, [("where it lies", lying)], padded=True)
        assert two.grippers_apart(right, left)
        assert pair_can_hold(seat, {"right": right, "left": left}, np.array([lying[:3, :3], goal[:3, :3]]))


def test_the_arm_planner_is_handed_exactly_those_pairs(dropped):
    current, lying, goal, pairs = dropped
    holding = two.with_pairs(current, "seat", [pairs])
    seat = holding.part("seat")
    assert len(seat.grasp_pairs) == len(pairs)
    trials, _notes = candidates(holding, seat, seat.grasps, np.array([lying, goal]))
    two_armed = [c for c in trials if len(c.sides) == 2]
    assert [c.label for c in two_armed] == [f"right/{r}+left/{lt}" for r, lt in seat.grasp_pairs]
    for candidate, (right, left) in zip(two_armed, pairs):
        assert np.allclose(candidate.grasps["right"].tool_in_part, right.tool_in_part)
        assert np.allclose(candidate.grasps["left"].tool_in_part, left.tool_in_part)


def test_a_block_gets_no_pair_its_tool_points_are_too_close():
    task = load_task(WORLDS / "three_blocks")
    block = task.part("block_b")
    assert two.hold_pairs(task, "block_b", (block.initial, block.goal), seed=0) == []


def test_the_two_arm_set_downs_on_a_resting_face_are_free_spots_on_the_table(dropped):
    current, lying, _goal, _pairs = dropped
    spots = list(two.through_set_downs(current, "seat", lying))
    assert 0 < len(spots) <= 3
    world = regrasp.scene_world(current, "seat")
    body = CollisionBody(current.part("seat").mesh)
    for _where, spot, depart in spots:
        body.set_pose(spot)
        assert not world.collides(body) and np.allclose(depart, regrasp.UP)
        lowest = (np.asarray(current.part("seat").mesh.vertices) @ spot[:3, :3].T + spot[:3, 3])[:, 2].min()
        assert 0.0 < lowest - 0.6 < 0.004  # resting on the table top (z 0.6 m), let go 3 mm up


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2, np.pi])
def test_the_right_hand_is_the_robots_right_whatever_way_its_base_is_turned(dropped, yaw):
    """A pair's right grasp is on the robot's right (its base frame), not at the world's lower
    y: with the base turned half round, the world's lower-y grasp is the robot's left."""
    _current, lying, _goal, pairs = dropped
    right, left = pairs[0]
    base = np.eye(4)
    base[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    base[:2, 3] = (0.3, -0.2)  # and moved
    in_base = np.linalg.inv(base) @ lying
    tr, tl = in_base @ right.tool_in_part, in_base @ left.tool_in_part
    if tr[1, 3] < tl[1, 3]:  # the robot sees right on its right: a pair
        assert two._pair_key(right, left, in_base) is not None
        assert two._pair_key(left, right, in_base) is None
    else:  # turned: the same grasps are a pair only the other way round
        assert two._pair_key(right, left, in_base) is None
        assert two._pair_key(left, right, in_base) is not None
    names = regrasp.fallen_pairs([right, left], in_base)
    expected = (right.name, left.name) if tr[1, 3] < tl[1, 3] else (left.name, right.name)
    assert names in ((), (expected,))  # (no pair when their approaches differ)


def test_hold_pairs_pair_by_the_turned_base(dropped):
    """The robot standing beyond the seat, turned half round to face it (its right at the
    world's higher y): pairs are found, each with its right grasp at the robot's right."""
    current, lying, _goal, _pairs = dropped
    base = np.eye(4)
    base[:2, :2] = [[-1.0, 0.0], [0.0, -1.0]]
    base[:2, 3] = 2.0 * lying[:2, 3]  # as far beyond the seat as the robot stood before it
    turned = dataclasses.replace(current, robot=dataclasses.replace(current.robot, base_pose=base))
    pairs = two.hold_pairs(turned, "seat", (lying,), seed=0)
    assert pairs
    for right, left in pairs:
        assert (lying @ right.tool_in_part)[1, 3] > (lying @ left.tool_in_part)[1, 3]  # world
        assert two.arm_reaches(turned, right, (lying,), "right")
