"""A recovery lifts a part out of the contact the physics left it in (issue 26):
real states recorded where ``bench recover``'s ``offset@2:20`` faults left a leg, pressed into
the seat's (kit_stool) or the top's (round_table) socket."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.model import load_task
from pr2_assembly.object_planning import Scene, start_blockers, start_check
from pr2_assembly.pipeline import replanning, unstick

STATES = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())
TOLERANCES = (0.01, float(np.radians(3.0)))  # the run's defaults (Settings)
CASES = {"kit_stool offset@2:20 seed 0": "leg_2", "round_table offset@2:20 seed 0": "leg_far_left"}


def _state(key):
    state = STATES[key]
    return load_task(WORLDS / state["world"]), {k: np.array(v) for k, v in state["poses"].items()}


@pytest.mark.parametrize("key", sorted(CASES))
def test_a_leg_pressed_into_its_socket_is_lifted_just_out_of_contact(key):
    task, poses = _state(key)
    leg = CASES[key]
    scene = Scene(task)
    assert not np.array_equal(unstick.nearest_free(scene, poses, leg), poses[leg])  # in contact
    freed, lifted = unstick.free_poses(task, poses, TOLERANCES)
    assert set(lifted) == {leg}  # the parts at their goal stay where they are
    assert 0.0 < lifted[leg] <= 1000.0 * max(unstick.LIFTS_M)
    moved = freed[leg][:3, 3] - poses[leg][:3, 3]
    assert moved[2] > 0.0  # out of the socket: up
    np.testing.assert_allclose(freed[leg][:3, :3], poses[leg][:3, :3])  # not turned
    assert np.array_equal(unstick.nearest_free(scene, freed, leg), freed[leg])  # free there
    for name in set(poses) - {leg}:
        assert np.array_equal(freed[name], poses[name])


def test_a_free_part_is_not_moved():
    task, poses = _state("kit_stool offset@2:20 seed 0")
    freed, _ = unstick.free_poses(task, poses, TOLERANCES)
    again, lifted = unstick.free_poses(task, freed, TOLERANCES)
    assert lifted == {}
    assert all(np.array_equal(again[n], freed[n]) for n in freed)


def test_offsets_go_up_smallest_first():
    moves = unstick.offsets()
    assert np.allclose(moves[0], [0.0, 0.0, unstick.LIFTS_M[0]])
    lifts = [m[2] for m in moves]
    assert lifts == sorted(lifts) and min(lifts) > 0.0
    assert len(moves) == len(unstick.LIFTS_M) * (1 + unstick.HEADINGS)


def test_only_a_contact_failure_asks_for_the_lift():
    assert any(s in "leg_2: start pose is in collision with seat" for s in replanning.STUCK_SIGNS)
    assert any(s in "cannot clear the start: leg_3 are buried or walled in" for s in replanning.STUCK_SIGNS)
    assert not any(s in "no free parking slot for top on the parking lot" for s in replanning.STUCK_SIGNS)


def _steps_from(task, poses):
    """The replan's task plan and remaining steps from ``poses`` (as :func:`replanning.replan`)."""
    from pr2_assembly import task_planning
    from pr2_assembly.pipeline import stations
    from pr2_assembly.pipeline.parking import with_parking

    current = stations.station_task(task, task.robot, poses)
    done = replanning._done_at_goal(current, TOLERANCES)
    ordering = stations.station_task(with_parking(task), current.robot, done)
    order = task_planning.plan(ordering)
    assert order.success, order.message
    return replanning.remaining_steps(order.steps, poses, TOLERANCES)


def test_a_side_panel_is_seated_against_the_bottom_board_where_a_knock_left_it():
    # drop@3: side_right fell and knocked the bottom board 7.4 mm (within the 10 mm tolerance,
    # so done); side_right's exact goal now overlaps the bottom board
    task, poses = _state("bookshelf drop@3 seed 0")
    steps = _steps_from(task, poses)
    assert steps[0].part == "side_right"
    scene = Scene(task)
    assert "bottom" in start_blockers(scene, poses, "side_right")(steps[0].target)
    moved, followed = unstick.follow_neighbours(task, steps, poses, TOLERANCES)
    assert followed["side_right"] == "bottom"
    assert start_check(scene, poses, "side_right")(moved[0].target)
    shift = poses["bottom"] @ np.linalg.inv(task.part("bottom").goal)
    np.testing.assert_allclose(moved[0].target, shift @ steps[0].target, atol=1e-9)
    for before, after in zip(steps, moved):  # every target stays within the tolerance of its goal
        assert np.linalg.norm(after.target[:3, 3] - before.target[:3, 3]) <= TOLERANCES[0]
        np.testing.assert_allclose(after.start, before.start)


def test_no_part_done_off_its_goal_leaves_every_target():
    task, poses = _state("bookshelf drop@3 seed 0")
    steps = _steps_from(task, poses)
    exact = {**poses, **{p.name: p.goal for p in task.parts if p.name in ("bottom", "side_left")}}
    moved, followed = unstick.follow_neighbours(task, steps, exact, TOLERANCES)
    assert followed == {}
    assert all(a is b for a, b in zip(moved, steps))


def test_a_block_fallen_into_the_slot_of_the_knocked_out_one_is_parked_first():
    # push@6: block_b was knocked out from between block_a and block_c, and block_c fell onto
    # block_a, into block_b's goal (tilted 0.3 deg, so the sweep saw only a contact)
    task, poses = _state("stacked_blocks push@6 seed 0")
    steps = _steps_from(task, poses)
    assert [(s.part, s.stage) for s in steps] == [
        ("block_c", "prepare"),
        ("block_b", "build"),
        ("block_c", "build"),
    ]
    lot = task.parking_lot
    assert lot.lower[0] <= steps[0].target[0, 3] <= lot.upper[0]
    assert lot.lower[1] <= steps[0].target[1, 3] <= lot.upper[1]


def test_a_replan_out_of_object_time_is_tried_once_with_twice_the_budget():
    from types import SimpleNamespace

    from pr2_assembly.model.errors import ErrorCode
    from pr2_assembly.model.plan_types import ObjectPlan

    budgets = []

    def plan_object_paths(task, steps, planner, seed, budget, turn_threads=False):
        budgets.append(budget)
        if len(budgets) == 1:
            return ObjectPlan(False, "leg: the time budget of 8.00 s was spent", ErrorCode.TIMEOUT, (), "leg")
        return ObjectPlan(True, "ok", ErrorCode.SUCCESS, ())

    arms = SimpleNamespace(success=True, motions=())
    backend = SimpleNamespace(plan_object_paths=plan_object_paths, plan_arm_motion=lambda *a, **k: arms)
    settings = SimpleNamespace(
        object_time_budget_s=8.0,
        planner="RRTConnect",
        velocity_scaling=1.0,
        acceleration_scaling=1.0,
        turn_threads=False,
        run_time_limit_s=900.0,
        time_limit_s=None,
    )
    said = []
    run = SimpleNamespace(
        backend=backend,
        settings=settings,
        arm_q={},
        progress=said.append,
        timed=lambda _stage, f: f(),
        report=SimpleNamespace(timings_s={}),
    )
    _paths, planned, why = replanning._plan_motions(run, None, [], 0, {})
    assert budgets == [8.0, 8.0 * replanning.BUDGET_GROWTH] and why == "" and planned is arms
    assert "time budget" in said[0]
    # a failure other than the budget is not tried again
    budgets.clear()
    backend.plan_object_paths = lambda *a, **_options: (
        budgets.append(a[-1])
        or ObjectPlan(
            False, "leg: start pose is in collision with seat", ErrorCode.START_IN_COLLISION, (), "leg"
        )
    )
    _paths, planned, why = replanning._plan_motions(run, None, [], 0, {"leg": np.eye(4)})
    assert budgets == [8.0] and planned is None and "start pose is in collision" in why


KNOCKED = "kit_chair push@2 seed 4"  # the seat slipped upside down against the knocked frame_left
STUCK_WHY = (
    "seat cannot be reached where it lies at [0.64, 0.012, 0.608] m "
    "(no part path: seat: start pose is in collision with frame_left)"
)


def test_a_start_in_contact_is_lifted_before_the_regrasps_run():
    task, poses = _state(KNOCKED)
    scene = Scene(task)
    assert not start_check(scene, poses, "seat")(poses["seat"])  # the replan's first failure
    assert unstick.lift_first(task, poses, TOLERANCES, STUCK_WHY)  # so the re-grasps wait
    freed, lifted = unstick.free_poses(task, poses, TOLERANCES)
    assert set(lifted) == {"frame_left"} and 0.0 < lifted["frame_left"] <= 2.0
    assert start_check(scene, freed, "seat")(freed["seat"])  # lifting the frame frees the seat
    # from the lifted poses the re-grasps run (once): nothing is left to lift
    assert not unstick.lift_first(task, freed, TOLERANCES, STUCK_WHY)


def test_other_failures_run_the_regrasps_at_once():
    task, poses = _state(KNOCKED)
    why = "seat cannot be reached where it lies (no arm motion: part seat (step 1/5): no usable grasp)"
    assert not unstick.lift_first(task, poses, TOLERANCES, why)
