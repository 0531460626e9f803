"""A re-grasp that fails on another knocked part (issue 26, ``pipeline/also_fallen.py``):
recorded where ``bench recover``'s kit_chair seed 2 ``drop@1`` left the frames (frame_right
dropped flat; frame_left, the base, which has no listed grasp, knocked flat by it). After
frame_right's grasps for the face it lies on, the plan failed on frame_left: it now gets its
own, then a set-down standing as at its goal beside frame_right placed, from which a grasp
carries it in."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.arm_planning.grasp_clearance import scene_clearance
from pr2_assembly.model import load_task
from pr2_assembly.pipeline import also_fallen, regrasp, stations, through_placement

STATE = json.loads((Path(__file__).parent / "data" / "recover_states_fastened.json").read_text())
TABLE_TOP_M = 0.6


@pytest.fixture(scope="module")
def knocked():
    state = STATE["kit_chair drop@1 seed 2"]
    task = load_task(WORLDS / state["world"])
    poses = {k: np.array(v) for k, v in state["poses"].items()}
    return task, poses, stations.station_task(task, task.robot, poses)


def test_the_base_frame_knocked_flat_gets_grasps_for_the_face_it_lies_on(knocked):
    task, poses, current = knocked
    frame = task.part("frame_left")
    assert frame.grasps == ()  # never moved by the first plan
    grown = regrasp.with_fallen_grasps(
        current, "frame_left", poses["frame_left"], frame.initial, 2, frame.goal
    )
    grasps = grown.part("frame_left").grasps
    assert len(grasps) == regrasp.FALLEN_GRASPS
    world = regrasp.scene_world(current, "frame_left")
    assert all(not scene_clearance(world, "frame_left", g, [("lies", poses["frame_left"])]) for g in grasps)


def test_it_is_set_down_standing_beside_the_placed_frame_and_carried_from_there(knocked):
    task, poses, current = knocked
    frame = task.part("frame_left")
    found = through_placement.placements(
        current, "frame_left", poses["frame_left"], frame.goal, 2, {"frame_right"}
    )
    assert found and all(f.picks and f.carries for f in found)
    first = found[0]
    np.testing.assert_allclose(first.pose[:3, :3], frame.goal[:3, :3], atol=1e-6)  # the goal's face first
    bottom = (np.asarray(frame.mesh.vertices) @ first.pose[:3, :3].T + first.pose[:3, 3])[:, 2].min()
    assert TABLE_TOP_M < bottom < TABLE_TOP_M + 0.02  # on the table, just over it
    at_goal = through_placement.goal_world(current, "frame_left", {"frame_right"})
    assert all(not scene_clearance(at_goal, "frame_left", g, [("goal", frame.goal)]) for g in first.carries)


def _run(task):
    settings = SimpleNamespace(position_tolerance_m=0.01, orientation_tolerance_rad=float(np.radians(3)))
    return SimpleNamespace(backend=SimpleNamespace(task=task), settings=settings, progress=lambda _m: None)


@pytest.mark.parametrize("plannable", [True, False])
def test_the_replan_adds_the_other_parts_grasps_then_its_set_down(knocked, plannable):
    task, poses, current = knocked
    seen, set_downs = [], []

    def plan_motions(_run, planned, _steps, _seed, _poses):
        seen.append(len(planned.part("frame_left").grasps))
        if plannable and planned.part("frame_left").grasps:
            return "paths", "arms", ""
        return SimpleNamespace(failed_part="frame_left"), None, "frame_left: no arm motion"

    def through(_run, planned, rest, _seed, _poses):
        set_downs.append((rest[1], len(planned.part("frame_left").grasps)))
        return "no resting face"

    right = task.part("frame_right")
    grown_right = regrasp.with_fallen_grasps(current, "frame_right", poses["frame_right"], right.initial, 2)
    failed = (SimpleNamespace(failed_part="frame_left"), "frame_left: no usable grasp")
    steps = [SimpleNamespace(part=n, target=task.part(n).goal) for n in ("frame_right", "frame_left")]
    grown, paths, arms, kept, why = also_fallen.replan(
        _run(task), grown_right, (steps, "frame_right", 2), failed, poses, (plan_motions, through)
    )
    assert seen == [regrasp.FALLEN_GRASPS] and kept == steps  # once, with frame_left's 24
    assert grown.part("frame_right").grasps == grown_right.part("frame_right").grasps
    assert len(grown.part("frame_left").grasps) == regrasp.FALLEN_GRASPS
    if plannable:
        assert (paths, arms, why) == ("paths", "arms", "") and set_downs == []
    else:  # then its set-down on another face, with its grasps; frame_left not tried twice
        assert arms is None and set_downs == [("frame_left", regrasp.FALLEN_GRASPS)]
        assert why == "frame_left: no arm motion; no resting face"


SPENT = "part seat (step 4/5): the call's time budget of 60 s was spent"


@pytest.mark.parametrize(
    ("first", "code", "spent_s", "budgets"),
    [
        (SPENT, "TIMEOUT", 0.0, [0.0, 180.0]),
        ("part seat (step 4/5): no usable grasp", "NO_GRASP", 0.0, [0.0]),  # not tried again
        # the error code decides, not the words: a timeout said otherwise is tried again,
        ("part seat (step 4/5): out of time", "TIMEOUT", 0.0, [0.0, 180.0]),
        # and another failure that mentions a budget is not
        ("part seat (step 4/5): no grasp within the call's time budget", "NO_GRASP", 0.0, [0.0]),
        # 100 s of the run's 900 left: grown all the same (work seconds), under a 100 s wall cap
        (SPENT, "TIMEOUT", 800.0, [0.0, 180.0]),
        # the run's time spent: no call at all
        (SPENT, "TIMEOUT", 900.0, []),
    ],
)
def test_a_replans_arm_call_out_of_its_budget_is_tried_once_with_three_times_it(
    first, code, spent_s, budgets
):
    from pr2_assembly.arm_planning import CALL_BUDGET_S, ArmPlan
    from pr2_assembly.model.errors import ErrorCode
    from pr2_assembly.model.plan_types import ObjectPlan
    from pr2_assembly.model.work_clock import WallCapError
    from pr2_assembly.pipeline import replan_motions, replanning

    asked = []

    def plan_arm_motion(*_args, call_budget_s=0.0, **_options):
        asked.append(call_budget_s)
        if len(asked) == 1:
            return ArmPlan(False, first, ErrorCode[code], (), "seat")
        return ArmPlan(True, "ok", ErrorCode.SUCCESS, ())

    paths = ObjectPlan(True, "ok", ErrorCode.SUCCESS, ())
    backend = SimpleNamespace(plan_object_paths=lambda *a, **k: paths, plan_arm_motion=plan_arm_motion)
    settings = SimpleNamespace(
        object_time_budget_s=8.0, planner="RRTConnect", velocity_scaling=1.0, acceleration_scaling=1.0,
        turn_threads=False, run_time_limit_s=900.0, time_limit_s=None,
    )  # fmt: skip
    report = SimpleNamespace(timings_s={"sim": spent_s})
    run = SimpleNamespace(backend=backend, settings=settings, arm_q={}, progress=lambda _m: None,
                          timed=lambda _stage, f: f(), report=report)  # fmt: skip
    if not budgets:  # the run's time limit is spent: the run ends with the wall cap's TIMEOUT
        with pytest.raises(WallCapError, match=r"the run's time limit of 900\.0 s is spent"):
            replanning._plan_motions(run, None, [], 0, {"seat": np.eye(4)})
        assert asked == []
        return
    _paths, arms, why = replanning._plan_motions(run, None, [], 0, {"seat": np.eye(4)})
    grown = replan_motions.ARM_BUDGET_GROWTH * CALL_BUDGET_S
    assert asked == budgets and budgets[-1:] in ([0.0], [grown])
    assert (arms is not None and why == "") if len(budgets) == 2 else (arms is None and first in why)


@pytest.mark.parametrize("budget", [float("nan"), -1.0])
def test_a_call_budget_that_bounds_nothing_is_refused_naming_the_field(budget):
    """A NaN budget is never spent (the node would plan unbounded and answer BUSY to all)."""
    from types import SimpleNamespace

    from pr2_assembly.srv import PlanArmMotionRequest, PlanArmMotionResponse

    from pr2_assembly.model import load_task
    from pr2_assembly.model.errors import RequestError
    from pr2_assembly.model.plan_types import PartPath, Step
    from pr2_assembly.robot.robot_model import package_root
    from pr2_assembly.ros import planner_calls

    task = load_task(package_root() / "worlds" / "three_blocks")
    part = task.parts[0]
    step = Step(part.name, "build", part.initial, part.goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    path = PartPath(part.name, np.array([part.initial, part.goal]), ("transfer",) * 2, 0.0, 0.0, 0.0, 0.0)
    fields = planner_calls.arm_request(task, "", [step], [path], 0, (1.0, 1.0), call_budget_s=budget)
    settings = SimpleNamespace(
        velocity_scaling=1.0, acceleration_scaling=1.0, time_budget_s=5.0, call_budget_s=0.0
    )
    with pytest.raises(RequestError, match=r"call_budget_s: expected a finite value >= 0"):
        planner_calls.answer_arm_motion(task, PlanArmMotionRequest(**fields), settings, PlanArmMotionResponse)
