"""The recovery's general rules (issue 26): a safe offset release, grasps for the face a
fallen part lies on, a set-down where it started, and the parking lots a recovery falls back on."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.cli import assemble as cli
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import Step
from pr2_assembly.pipeline import parking, regrasp
from pr2_assembly.simulation import Simulation
from pr2_assembly.simulation.faults import OFFSET_LIFTS_M, OFFSET_OVERLAP_M, _overlaps, free_release

FINGERTIP_REACH_M = 0.031  # padded fingertips reach this far past the tool point (arm_collision)


@pytest.fixture(scope="module")
def task():
    return load_task(WORLDS / "three_blocks")


def _rot_x(angle: float, position) -> np.ndarray:
    pose = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    pose[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    pose[:3, 3] = position
    return pose


# ----------------------------------------------------------------------------- offset release
def _two_blocks_side_by_side(task):
    """A simulation with block_b 1 cm to the +x side of block_a, both on the table."""
    sim = Simulation(task)
    a = np.asarray(sim.parts["block_a"].body.getPosition())
    sim.parts["block_b"].body.setPosition(tuple(a + np.array([0.06, 0.0, 0.0])))
    return sim, a


def test_an_offset_into_a_neighbour_is_turned_or_shortened_never_into_it(task):
    sim, start = _two_blocks_side_by_side(task)
    position = free_release(sim, "block_a", start, np.array([0.03, 0.0, 0.0]))
    assert position[0] - start[0] < 0.01 + 1e-9  # not 2 cm into block_b
    assert np.linalg.norm(position[:2] - start[:2]) <= 0.03 + 1e-9
    assert 0.0 < position[2] - start[2] <= max(OFFSET_LIFTS_M) + 1e-9
    sim.parts["block_a"].body.setPosition(tuple(position))
    assert all(d <= OFFSET_OVERLAP_M for d in _overlaps(sim, "block_a").values())


def test_an_offset_into_free_space_is_applied_in_full(task):
    sim, start = _two_blocks_side_by_side(task)
    position = free_release(sim, "block_a", start, np.array([-0.03, 0.0, 0.0]))
    np.testing.assert_allclose(position - start, [-0.03, 0.0, OFFSET_LIFTS_M[0]], atol=1e-9)


def test_an_offset_release_moves_the_part_by_what_was_asked_not_metres(tmp_path):
    out = tmp_path / "out"
    args = ["--task", str(WORLDS / "three_blocks"), "--out", str(out), "--no-images"]
    cli.main([*args, "--inject", "offset@2:20", "--attempts", "1", "--max-recoveries", "0"])
    report = json.loads((out / "report.json").read_text())
    (event,) = report["events"]
    assert event["part"] == "block_b" and event["error_mm"] < 20.0 + 80.0  # shift + lift at most
    errors = {p["part"]: p["position_error_m"] for p in report["final"]}
    assert errors["block_b"] < 0.1  # 20 mm off its target, not launched
    assert max(errors.values()) < 1.0  # block_c, not placed, where it started


# ----------------------------------------------------------------------------- fallen parts
def test_a_part_lying_as_it_started_gets_no_extra_grasps(task):
    part = task.part("block_a")
    assert regrasp.fallen_grasps(part, part.initial, part.initial, seed=0) == ()


def test_a_toppled_part_gets_grasps_from_above_whose_fingertips_clear_its_support(task):
    part = task.part("block_a")
    lying = _rot_x(np.pi / 2, part.initial[:3, 3])  # on its side, same place
    grasps = regrasp.fallen_grasps(part, lying, part.initial, seed=0)
    assert grasps and all(g.name.startswith(f"{regrasp.FALLEN_PREFIX}_") for g in grasps)
    bottom = min(np.asarray(part.mesh.vertices) @ lying[:3, :3].T[:, 2]) + lying[2, 3]
    best = lying @ grasps[0].tool_in_part
    assert best[:3, 0] @ [0, 0, -1] > 0.99  # from above
    assert best[2, 3] + FINGERTIP_REACH_M * best[2, 0] > bottom  # the fingertips stop above it


def test_fallen_grasps_are_added_to_the_listed_ones_of_that_part_only(task):
    lying = _rot_x(np.pi / 2, task.part("block_a").initial[:3, 3])
    more = regrasp.with_fallen_grasps(task, "block_a", lying, task.part("block_a").initial, seed=0)
    assert more.part("block_a").grasps[: len(task.part("block_a").grasps)] == task.part("block_a").grasps
    assert len(more.part("block_a").grasps) > len(task.part("block_a").grasps)
    assert more.part("block_b") is task.part("block_b")
    same = regrasp.with_fallen_grasps(
        task, "block_a", task.part("block_a").initial, task.part("block_a").initial, 0
    )
    assert same is task


def test_a_set_down_where_it_started_goes_before_the_parts_move_which_then_starts_there():
    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    lying, initial, goal = _rot_x(1.2, [0.5, 0.2, 0.61]), _rot_x(0.0, [0.4, 0.3, 0.62]), np.eye(4)
    rack_out = np.array([1.0, 0.0, 0.0])
    first_plan = [Step("a", "build", initial, goal, rack_out, down)]
    depart = regrasp.first_depart(first_plan, "a", initial)
    np.testing.assert_array_equal(depart, rack_out)  # out of its slot as first planned
    steps = [Step("b", "build", np.eye(4), goal, up, down), Step("a", "build", lying, goal, up, down)]
    planned = regrasp.with_regrasp(steps, "a", lying, initial, depart)
    assert [(s.part, s.stage) for s in planned] == [("b", "build"), ("a", "prepare"), ("a", "build")]
    set_down, moved = planned[1], planned[2]
    assert pose_error(set_down.start, lying) == (0.0, 0.0) and pose_error(set_down.target, initial) == (
        0.0,
        0.0,
    )
    np.testing.assert_array_equal(set_down.approach, -rack_out)  # back in the way it came out
    assert pose_error(moved.start, initial) == (0.0, 0.0)
    np.testing.assert_array_equal(moved.depart, rack_out)
    np.testing.assert_array_equal(moved.target, goal)


def test_regrasp_only_for_a_part_off_where_it_started():
    initial = _rot_x(0.0, [0.4, 0.3, 0.62])
    assert not regrasp.regrasp_needed("a", {"a": initial}, initial, (0.01, 0.1))
    assert regrasp.regrasp_needed("a", {"a": _rot_x(0.5, [0.4, 0.3, 0.62])}, initial, (0.01, 0.1))


# ----------------------------------------------------------------------------- parking
def test_the_surface_lot_is_the_table_top_the_parts_started_on_within_reach(task):
    lot = parking.surface_lot(task)
    table = next(o for o in task.obstacles if o.name == "work_table")
    top = float(np.max(np.asarray(table.mesh.vertices) @ table.pose[:3, :3].T[:, 2] + table.pose[2, 3]))
    assert lot.z == pytest.approx(top, abs=1e-6)
    base = task.robot.base_pose[:2, 3]
    assert np.all(np.array(lot.lower) >= base - parking.REACH_M - 1e-9)
    assert np.all(np.array(lot.upper) <= base + parking.REACH_M + 1e-9)
    starts = np.array([p.initial[:2, 3] for p in task.parts])
    assert np.all(starts > np.array(lot.lower)) and np.all(starts < np.array(lot.upper))


def test_the_fallback_lots_are_the_footprints_only_after_a_lot_of_its_own(task):
    assert parking.fallback_lots(task) == [parking.surface_lot(task)]  # no lot: footprints come first
    import dataclasses

    own = dataclasses.replace(task, parking_lot=parking.footprint_lot(task))
    assert parking.fallback_lots(own) == [parking.footprint_lot(task), parking.surface_lot(task)]


def test_set_down_spots_are_where_it_started_then_nearer_its_goal_resting_as_at_the_goal(task):
    part = task.part("block_a")
    lying = _rot_x(0.3, [0.40, -0.40, 0.63])  # tilted, leaning on something
    spots = regrasp.set_down_spots((), part, lying, part.initial, part.goal)
    assert spots[0][0] == "where it started"
    assert pose_error(spots[0][1], part.initial) == (0.0, 0.0)
    vertices = np.asarray(part.mesh.vertices)
    lowest_now = (vertices @ lying[:3, :3].T)[:, 2].min() + lying[2, 3]
    for share, (_where, pose, depart) in zip(regrasp.NEARER_SHARES, spots[1:]):
        np.testing.assert_allclose(pose[:3, :3], part.goal[:3, :3])
        np.testing.assert_allclose(pose[:2, 3], lying[:2, 3] + share * (part.goal[:2, 3] - lying[:2, 3]))
        lowest = (vertices @ pose[:3, :3].T)[:, 2].min() + pose[2, 3]
        assert lowest == pytest.approx(lowest_now + regrasp.NEARER_LIFT_M)
        np.testing.assert_array_equal(depart, [0.0, 0.0, 1.0])


def _from_above(name: str, y: float):
    from pr2_assembly.model import Grasp

    tool = np.eye(4)
    tool[:3, :3] = [[0, 1, 0], [0, 0, 1], [-1, 0, 0]]  # x (approach) down, y (closing) along world x
    tool[:3, 3] = [0.0, y, 0.0]
    return Grasp(name, "any", tool, 0.03)


def test_fallen_pairs_pair_parallel_grasps_far_enough_apart_right_hand_right():
    grasps = (_from_above("f0", 0.1), _from_above("f1", -0.1), _from_above("f2", 0.0))
    assert regrasp.fallen_pairs(grasps, np.eye(4)) == (("f1", "f0"),)  # 0.1 m spans are too short
    flipped = _rot_x(np.pi, [0.0, 0.0, 0.0])  # the part turned over: y mirrored
    assert regrasp.fallen_pairs(grasps, flipped) == (("f0", "f1"),)  # the right hand at lower y
    across = _from_above("f3", -0.1)
    across.tool_in_part[:3, 0] *= -1.0  # approaching from the other side
    assert regrasp.fallen_pairs((grasps[0], across), np.eye(4)) == ()


def test_no_regrasp_is_tried_for_a_part_that_fell_off_the_table(task):
    on_table = task.part("block_a").initial
    assert regrasp.below_surface(task, "block_a", on_table) == ""
    on_floor = on_table.copy()
    on_floor[2, 3] = 0.03
    assert "fell off the work surface" in regrasp.below_surface(task, "block_a", on_floor)


def test_a_fault_scheduled_after_a_reset_still_fires():
    """A reset (the clock goes back) drops the old run's pending faults, not one scheduled after it."""
    from types import SimpleNamespace

    from pr2_assembly.simulation import FaultSchedule

    sim = SimpleNamespace(time_s=5.0, parts={"block_a": None}, observer=None)
    faults = FaultSchedule()
    faults.attach(sim)
    sim.observer(sim)  # the run before: the clock stood at 5 s
    sim.time_s = 0.0  # reset; a new run schedules before the simulation steps again
    ok, message = faults.schedule("push", "block_a", 0.0, 0.5, seed=3, label="push@1")
    assert ok and "scheduled" in message
    sim.observer(sim)  # still at 0 s: the new fault must survive the reset check
    assert [p.label for p in faults.pending] == ["push@1"]


def test_a_toppled_part_s_grasps_rank_first_those_an_arm_reaches_lying_and_at_its_goal(task):
    part = task.part("block_b")
    lying = _rot_x(np.pi / 2, part.initial[:3, 3])  # on its side; it stands at its goal
    base = np.asarray(task.robot.base_pose)[:3, 3]
    plain = regrasp.fallen_grasps(part, lying, part.initial, seed=0)
    ranked = regrasp.fallen_grasps(part, lying, part.initial, seed=0, reach=(task, part.goal))
    assert sorted(g.tool_in_part.tobytes() for g in ranked) == sorted(g.tool_in_part.tobytes() for g in plain)
    best = ranked[0]
    assert regrasp.one_arm_reaches(task, best, [lying, part.goal])
    at_goal = part.goal @ best.tool_in_part
    assert regrasp.approach_score(at_goal, base) > 0.0  # neither up nor toward the robot there
    flags = [regrasp.one_arm_reaches(task, g, [lying, part.goal]) for g in ranked]
    assert flags == sorted(flags, reverse=True)  # every reachable one before the others


def test_the_approach_score_prefers_down_and_away_from_the_robot():
    base = np.zeros(3)
    tool = np.eye(4)
    tool[:3, 3] = (0.6, 0.0, 0.7)
    scores = {}
    for name, approach in {
        "away": (1, 0, 0),
        "down": (0, 0, -1),
        "up": (0, 0, 1),
        "back": (-1, 0, 0),
    }.items():
        tool[:3, 0] = approach
        scores[name] = regrasp.approach_score(tool, base)
    assert scores["away"] == pytest.approx(scores["down"]) == pytest.approx(np.sqrt(0.5))
    assert scores["up"] == pytest.approx(scores["back"]) == pytest.approx(-np.sqrt(0.5))


def test_the_rim_and_the_lot_are_one_surface_search_cut_to_reach_or_not(task):
    """``parking.surface_top``: the table's real rim for the rim slide, the same search cut to
    the arms' reach for the lot; the largest surface is judged as cut (a far wider table out of
    reach loses to the one the robot stands at)."""
    import dataclasses

    table = next(o for o in task.obstacles if o.name == "work_table")
    points = np.asarray(table.mesh.vertices) @ table.pose[:3, :3].T + table.pose[:3, 3]
    lower, upper, z = parking.surface_top(task, parking.surface_lot(task).z)
    assert np.allclose(lower, points[:, :2].min(axis=0)) and np.allclose(upper, points[:, :2].max(axis=0))
    lot = parking.surface_lot(task)
    base = task.robot.base_pose[:2, 3]
    assert lot.z == z and np.allclose(lot.lower, np.maximum(lower, base - parking.REACH_M))
    assert np.allclose(lot.upper, np.minimum(upper, base + parking.REACH_M))
    far = np.array(table.pose, dtype=float)
    far[0, 3] += 10.0  # 10 m away, three times as wide
    wide = dataclasses.replace(table, name="far_table", mesh=table.mesh.copy().apply_scale([3.0, 3.0, 1.0]))
    wide = dataclasses.replace(wide, pose=far)
    scaled_z = float((np.asarray(wide.mesh.vertices) @ far[:3, :3].T + far[:3, 3])[:, 2].max())
    assert abs(scaled_z - z) <= parking.SUPPORT_M  # the same height (a box scaled in x, y only)
    both = dataclasses.replace(task, obstacles=(*task.obstacles, wide))
    assert parking.surface_lot(both) == lot  # the far table is out of reach
    assert parking.surface_top(both, z)[0][0] > lower[0] + 5.0  # uncut, the wider far one
