"""The station view over ROS: StationView / HeldGrasp / JointPositions conversions and the base
track (generated messages, no ROS master). A station's view sent as a message and rebuilt by a
node plans exactly what the pipeline plans in process."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import WORLDS
from pr2_assembly.msg import JointPositions, StationView

from pr2_assembly import base_planning, object_planning, task_planning
from pr2_assembly.model import RobotSetup, load_task
from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.pipeline.stations import BaseRequest, station_task
from pr2_assembly.robot.base import BASE_JOINTS, TORSO_JOINT, planar_pose
from pr2_assembly.ros import conversions as conv
from pr2_assembly.ros.planner_calls import arm_options


@pytest.fixture(scope="module")
def task():
    return load_task(WORLDS / "three_blocks")


def _seen(task):
    """three_blocks from another station: block_a moved, block_b offering one right-arm grasp."""
    robot = RobotSetup(planar_pose(-0.35, 0.2, 0.3), 0.25)
    poses = {p.name: p.initial for p in task.parts}
    poses["block_a"] = pose_from_xyzrpy([0.55, -0.3, poses["block_a"][2, 3], 0.0, 0.0, 0.7])
    seen = station_task(task, robot, poses)
    grasp = task.part("block_b").grasps[0]
    return base_planning.restrict_grasps(seen, "block_b", {"right": grasp})


def _steps(task):
    """The task's verified order."""
    return task_planning.plan(task).steps


def test_a_station_view_round_trips_to_the_same_task(task):
    seen = _seen(task)
    msg = conv.station_to_msg(seen, task)
    assert msg.parts == ["block_a"] and [g.part for g in msg.only_grasps] == ["block_b"]
    back = conv.msg_to_station(task, msg)
    np.testing.assert_allclose(back.robot.base_pose, seen.robot.base_pose, atol=1e-12)
    assert back.robot.torso_height == seen.robot.torso_height
    for a, b in zip(back.parts, seen.parts):
        np.testing.assert_allclose(a.initial, b.initial, atol=1e-12)
        assert [(g.name, g.arm) for g in a.grasps] == [(g.name, g.arm) for g in b.grasps]
        assert a.grasp_pairs == b.grasp_pairs
        for g, h in zip(a.grasps, b.grasps):
            np.testing.assert_allclose(g.tool_in_part, h.tool_in_part, atol=1e-12)


def test_an_empty_station_view_is_the_task_as_loaded(task):
    assert conv.msg_to_station(task, StationView()) is task
    same = conv.msg_to_station(task, conv.station_to_msg(task, task))  # only the robot setup sent
    assert [p.initial is q.initial for p, q in zip(same.parts, task.parts)] == [True] * len(task.parts)
    np.testing.assert_allclose(same.robot.base_pose, task.robot.base_pose)


def test_the_rebuilt_view_plans_the_same_paths_as_in_process(task):
    seen = _seen(task)
    steps = [
        dataclasses.replace(s, start=seen.part(s.part).initial) for s in _steps(task) if s.part == "block_a"
    ]
    direct = object_planning.plan(seen, steps, seed=4, time_budget_s=5.0)
    rebuilt = object_planning.plan(
        conv.msg_to_station(task, conv.station_to_msg(seen, task)), steps, seed=4, time_budget_s=5.0
    )
    assert direct.success, direct.message
    assert rebuilt.success and len(rebuilt.paths) == len(direct.paths)
    for a, b in zip(direct.paths, rebuilt.paths):
        np.testing.assert_allclose(a.poses, b.poses, atol=1e-9)


def _broken(task, edit):
    msg = conv.station_to_msg(_seen(task), task)
    edit(msg)
    return msg


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda m: m.base_pose.append(m.base_pose[0]), "station: base_pose and torso_height"),
        (lambda m: setattr(m.base_pose[0].orientation, "w", math.nan), r"station.base_pose\[0\]"),
        (lambda m: setattr(m, "torso_height", [0.5]), r"station.torso_height\[0\]: torso height 0.5"),
        (lambda m: m.parts.append("block_a"), "station.part_poses: 1 poses for 2 parts"),
        (lambda m: setattr(m, "parts", ["table_leg"]), r"station.parts\[0\]: 'table_leg'"),
        (lambda m: setattr(m.part_poses[0].position, "x", math.inf), r"station.part_poses\[0\]"),
        (lambda m: setattr(m.only_grasps[0], "side", "middle"), r"station.only_grasps\[0\].side"),
        (lambda m: setattr(m.only_grasps[0], "width", -0.01), r"station.only_grasps\[0\].width"),
        (lambda m: setattr(m.only_grasps[0], "part", "nope"), r"station.only_grasps\[0\].part: 'nope'"),
        (lambda m: m.only_grasps.append(m.only_grasps[0]), r"station.only_grasps\[1\]: block_b has two"),
    ],
)
def test_a_malformed_station_view_names_the_field(task, edit, field):
    with pytest.raises(RequestError, match=field):
        conv.msg_to_station(task, _broken(task, edit))


def test_a_free_flying_task_takes_no_station():
    free = dataclasses.replace(load_task(WORLDS / "three_blocks"), robot=None)
    msg = StationView(base_pose=[conv.pose_to_msg(np.eye(4))])
    with pytest.raises(RequestError, match="has no robot"):
        conv.msg_to_station(free, msg)


def test_joint_positions_and_held_grasps_round_trip(task):
    q = {"r_shoulder_pan_joint": -0.4, "r_elbow_flex_joint": -1.2}
    assert conv.msg_to_joints(conv.joints_to_msg(q), "start_state") == q
    with pytest.raises(RequestError, match="start_state: 1 names for 2 positions"):
        conv.msg_to_joints(JointPositions(name=["a"], position=[0.0, 1.0]), "start_state")
    with pytest.raises(RequestError, match=r"start_state\.position: NaN"):
        conv.msg_to_joints(JointPositions(name=["a"], position=[math.nan]), "start_state")
    grasp = task.part("block_a").grasps[0]
    part, side, back = conv.msg_to_grasp(conv.grasp_to_msg("block_a", "left", grasp), "start_held[0]")
    assert (part, side, back.name, back.arm, back.width) == (
        "block_a",
        "left",
        grasp.name,
        grasp.arm,
        grasp.width,
    )
    np.testing.assert_allclose(back.tool_in_part, grasp.tool_in_part, atol=1e-12)


def _arm_request(held=(), names=(), positions=(), hold_last=False):
    from pr2_assembly.srv import PlanArmMotionRequest

    return PlanArmMotionRequest(
        start_held=list(held), start_state=JointPositions(name=list(names), position=list(positions)),
        hold_last=hold_last,
    )  # fmt: skip


def test_the_arm_options_of_a_request(task):
    steps = _steps(task)
    grasp = task.part(steps[0].part).grasps[0]
    held = conv.grasp_to_msg(steps[0].part, "right", grasp)
    options = arm_options(_arm_request([held], ["r_shoulder_pan_joint"], [0.1], True), steps)
    assert options["hold_last"] and options["start_q"] == {"r_shoulder_pan_joint": 0.1}
    assert set(options["held"]) == {"right"} and options["held"]["right"].name == grasp.name
    assert arm_options(_arm_request(), steps) == {"hold_last": False}
    other = conv.grasp_to_msg(steps[1].part, "right", grasp)
    with pytest.raises(RequestError, match=r"start_held\[0\].part: .* is not the first step's part"):
        arm_options(_arm_request([other]), steps)
    with pytest.raises(RequestError, match=r"start_held\[1\].side: two grasps on the right arm"):
        arm_options(_arm_request([held, held]), steps)


def test_a_base_request_and_a_measured_track_convert():
    times = np.array([0.5, 1.0, 1.5])
    positions = np.array([[0.1, 0.0, 0.0, 0.2], [0.2, 0.05, 0.1, 0.2], [0.3, 0.1, 0.2, 0.21]])
    msg = conv.trajectory_to_msg(BaseRequest((*BASE_JOINTS, TORSO_JOINT), times, positions))
    back = conv.msg_to_trajectory(msg)
    assert back.joint_names == (*BASE_JOINTS, TORSO_JOINT)
    np.testing.assert_allclose(back.times, times)
    np.testing.assert_allclose(back.positions, positions)
    assert not msg.points[0].velocities  # positions only: the base controller interpolates
    track = positions[:, :3]
    measured = conv.track_to_msg(track, np.array([0.0, 0.01, 0.015]))
    assert measured.joint_names == list(BASE_JOINTS)
    np.testing.assert_allclose(conv.msg_to_track(measured), track)
    assert conv.msg_to_track(type(measured)()).shape == (0, 3)  # a rejected goal measured nothing
