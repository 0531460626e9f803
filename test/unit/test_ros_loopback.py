"""The station-by-station planning through the planner services' messages, without a ROS master:
requests built as RosBackend builds them, sent through the wire format, answered as the planner
nodes answer them. A pick, drive and place of two_tables plans the same base plan and the same
motions as in process."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest
from conftest import WORLDS
from pr2_assembly.srv import (
    PlanArmMotionRequest,
    PlanArmMotionResponse,
    PlanBaseRequest,
    PlanBaseResponse,
    PlanObjectPathsRequest,
    PlanObjectPathsResponse,
)

from pr2_assembly import task_planning
from pr2_assembly.model import load_task
from pr2_assembly.pipeline import AssemblyReport, InProcessBackend, Settings
from pr2_assembly.pipeline.stations import plan_motion
from pr2_assembly.ros import arm_planner_node, object_planner_node, planner_calls, task_planner_node
from pr2_assembly.ros.conversions import msg_to_base_plan
from pr2_assembly.ros.responses import service_handler


def _wire(msg):
    """``msg`` serialised and read back, as it crosses a ROS connection."""
    buffer = io.BytesIO()
    msg.serialize(buffer)
    return type(msg)().deserialize(buffer.getvalue())


class LoopbackBackend(InProcessBackend):
    """In-process simulation; base, object and arm planning through the services' messages."""

    def plan_base(self, steps, seed, budget_s):
        fields = planner_calls.base_request("", steps, seed, budget_s)
        settings = task_planner_node.Settings()
        answer = service_handler(PlanBaseResponse)(
            lambda r: planner_calls.answer_plan_base(self.task, r, settings, PlanBaseResponse)[0]
        )
        return msg_to_base_plan(_wire(answer(_wire(PlanBaseRequest(**fields)))), self.task)

    def plan_object_paths(self, task, steps, planner, seed, budget_s, *, turn_threads=False):
        seen = None if task is self.task else task  # as RosBackend sends it
        fields = planner_calls.object_request(
            self.task, "", steps, planner, seed, budget_s, seen, turn_threads
        )
        settings = object_planner_node.Settings()
        answer = service_handler(PlanObjectPathsResponse)(
            lambda r: planner_calls.answer_object_paths(self.task, r, settings, PlanObjectPathsResponse)[0]
        )
        return planner_calls.object_plan(_wire(answer(_wire(PlanObjectPathsRequest(**fields)))))

    def plan_arm_motion(self, task, steps, paths, seed, vel, acc, **options):
        seen = None if task is self.task else task
        fields = planner_calls.arm_request(self.task, "", steps, paths, seed, (vel, acc), seen, **options)
        settings = arm_planner_node.Settings()
        answer = service_handler(PlanArmMotionResponse)(
            lambda r: planner_calls.answer_arm_motion(self.task, r, settings, PlanArmMotionResponse)[0]
        )
        return planner_calls.arm_plan(_wire(answer(_wire(PlanArmMotionRequest(**fields)))))


def _planned(backend, steps, seed: int):
    report = AssemblyReport(task=backend.task.name, seed=seed)
    ok = plan_motion(
        backend, report, Settings(seed=seed), steps, seed, lambda _m: None, lambda _s, call: call()
    )
    return ok, report


@pytest.fixture(scope="module")
def two_tables_first_leg():
    task = load_task(WORLDS / "two_tables")
    return task, list(task_planning.plan(task).steps[:1])


def test_a_pick_drive_place_plans_the_same_through_the_messages(two_tables_first_leg):
    task, steps = two_tables_first_leg
    ok, direct = _planned(InProcessBackend(task), steps, seed=1)
    assert ok, direct.base_plan.message if direct.arm_plan is None else direct.arm_plan.message
    assert any(m.held is not None for m in direct.base_plan.moves)  # the leg is picked, driven, placed
    ok, sent = _planned(LoopbackBackend(task), steps, seed=1)
    assert ok, sent.arm_plan.message if sent.arm_plan is not None else sent.object_plan.message
    assert [m.as_dict() for m in sent.base_plan.moves] == [m.as_dict() for m in direct.base_plan.moves]
    for a, b in zip(sent.base_plan.moves, direct.base_plan.moves):
        np.testing.assert_allclose(a.trajectory.positions, b.trajectory.positions, atol=1e-12)
        np.testing.assert_allclose(a.trajectory.times, b.trajectory.times, atol=1e-9)
    for a, b in zip(sent.base_plan.stations, direct.base_plan.stations):
        np.testing.assert_allclose(a.base_pose, b.base_pose, atol=1e-12)
    assert [s.part for s in sent.base_plan.steps] == [s.part for s in direct.base_plan.steps]
    assert len(sent.arm_plan.motions) == len(direct.arm_plan.motions) == 2
    for a, b in zip(sent.arm_plan.motions, direct.arm_plan.motions):
        assert (a.part, a.arms, a.grasp_names) == (b.part, b.arms, b.grasp_names)
        assert [s.kind for s in a.segments] == [s.kind for s in b.segments]
        for g, h in zip(a.grasps, b.grasps):
            np.testing.assert_allclose(g.tool_in_part, h.tool_in_part, atol=1e-9)
        for s, t in zip(a.segments, b.segments):
            if t.trajectory is not None:
                np.testing.assert_allclose(s.trajectory.positions, t.trajectory.positions, atol=1e-6)
    final = direct.arm_plan.final_positions
    assert sent.arm_plan.final_positions == pytest.approx(final, abs=1e-9)


def test_a_task_within_reach_plans_no_base_move_through_the_messages():
    task = load_task(WORLDS / "three_blocks")
    steps = list(task_planning.plan(task).steps)
    plan = LoopbackBackend(task).plan_base(steps, seed=0, budget_s=5.0)
    assert plan.success, plan.message
    assert plan.moves == () and len(plan.stations) == len(steps)
    for station in plan.stations:
        np.testing.assert_allclose(station.base_pose, task.robot.base_pose, atol=1e-12)
        assert station.torso_height == task.robot.torso_height
    free = LoopbackBackend(dataclasses.replace(task, robot=None)).plan_base(steps, seed=0, budget_s=5.0)
    assert not free.success and "no base to plan" in free.message
