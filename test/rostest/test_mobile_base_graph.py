#!/usr/bin/env python3
"""rostest: the mobile base over ROS. Tasks built here, whose start station reaches nothing, are
assembled through the planner nodes and the simulator: three_blocks with the PR2 1.1 m away (one
base move, planned by station and driven by ``base_controller``), and one leg of two_tables
(picked on the side table, driven in hand, placed on the pedestal). The parts end at their goals;
``odom -> base_footprint`` on /tf is where the base was driven. The base and torso controllers
refuse malformed goals with a clear error and keep serving."""

import math
import shutil
import sys
import tempfile
import time
import unittest
from pathlib import Path

import actionlib
import numpy as np
import roslaunch
import rospkg
import rospy
import rostest
import tf2_ros
import yaml
from pr2_assembly.msg import (
    FollowJointTrajectoryAction,
    FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult,
)
from pr2_assembly.srv import GetPartPoses
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pr2_assembly.model import frames, load_task
from pr2_assembly.model.geometry import pose_error, pose_from_quat
from pr2_assembly.pipeline.stages import Settings, assemble
from pr2_assembly.robot.base import BASE_JOINTS, TORSO_JOINT, planar
from pr2_assembly.ros.conversions import msg_to_pose, msg_to_track
from pr2_assembly.ros.ros_backend import RosBackend

START = [-0.6, 0.3, 0.0, 0.0, 0.0, 0.4]  # base_footprint 1.1 m from the blocks, turned 0.4 rad
OK, INVALID_GOAL, INVALID_JOINTS = (
    FollowJointTrajectoryResult.SUCCESSFUL,
    FollowJointTrajectoryResult.INVALID_GOAL,
    FollowJointTrajectoryResult.INVALID_JOINTS,
)


def _task_copy(world: str, name: str, edit) -> Path:
    """``worlds/<world>`` copied to a scratch folder as ``name``, its task.yaml changed by ``edit``."""
    source = Path(rospkg.RosPack().get_path("pr2_assembly")) / "worlds" / world
    folder = Path(tempfile.mkdtemp(prefix="mobile_base_")) / name
    shutil.copytree(source, folder)
    data = yaml.safe_load((folder / "task.yaml").read_text())
    data["name"] = name
    edit(data)
    (folder / "task.yaml").write_text(yaml.safe_dump(data))
    return folder


def _far_three_blocks() -> Path:
    """three_blocks with the robot's start station out of reach."""
    return _task_copy("three_blocks", "far_three_blocks", lambda d: d["robot"].update(base_pose=START))


def _one_side_table_leg() -> Path:
    """two_tables with only the pedestal and the leg that lies on the side table, 2 m away."""
    keep = ("pedestal", "leg_far_right")
    return _task_copy(
        "two_tables", "one_leg", lambda d: d.update(parts=[p for p in d["parts"] if p["name"] in keep])
    )


def _wait(client, timeout_s: float = 60.0) -> bool:
    """Wait for the goal on the wall clock (sim time may run faster or stop)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if client.wait_for_result(rospy.Duration(0.2)):
            return True
    return False


def _trajectory(names, points) -> JointTrajectory:
    """``points``: (t, positions) pairs."""
    msg = JointTrajectory(joint_names=list(names))
    msg.points = [
        JointTrajectoryPoint(positions=p, time_from_start=rospy.Duration.from_sec(t)) for t, p in points
    ]
    return msg


class MobileBaseGraph(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("mobile_base_test")
        cls.launch = roslaunch.scriptapi.ROSLaunch()
        cls.launch.start()
        cls.simulator, cls.folders = None, []
        cls._start_simulator(_far_three_blocks())
        for name in ("/task_planner/plan_task", "/arm_planner/plan_arm_motion"):
            rospy.wait_for_service(name, timeout=60.0)
        cls.tf = tf2_ros.Buffer()
        cls.listener = tf2_ros.TransformListener(cls.tf)
        cls.clients = {}
        for name in ("base", "torso"):
            client = actionlib.SimpleActionClient(
                f"{name}_controller/follow_joint_trajectory", FollowJointTrajectoryAction
            )
            assert client.wait_for_server(rospy.Duration(60.0)), name
            cls.clients[name] = client

    @classmethod
    def _start_simulator(cls, folder: Path) -> None:
        """(Re)start the simulator node on the task in ``folder``."""
        if cls.simulator is not None:
            cls.simulator.stop()  # its clock starts again from 0 in the new one (tf2 clears its buffer)
            while cls.simulator.is_alive():
                time.sleep(0.1)
        cls.folders.append(folder)
        cls.task = load_task(folder)
        rospy.set_param("/simulator/task", str(folder))
        node = roslaunch.core.Node(
            "pr2_assembly", "simulator", name="simulator", namespace="/", output="screen"
        )
        cls.simulator = cls.launch.launch(node)
        rospy.wait_for_service("/simulator/reset", timeout=60.0)

    @classmethod
    def tearDownClass(cls):
        cls.simulator.stop()
        cls.launch.stop()
        for folder in cls.folders:
            shutil.rmtree(folder.parent, ignore_errors=True)

    def _assert_at_goals(self):
        poses = rospy.ServiceProxy("/simulator/get_part_poses", GetPartPoses)()
        for name, msg in zip(poses.parts, poses.poses):
            position, rotation = pose_error(msg_to_pose(msg), self.task.part(name).goal)
            self.assertLess(position, 0.01, name)
            self.assertLess(rotation, math.radians(3.0), name)

    def _assert_base_at(self, station: np.ndarray):
        """odom -> base_footprint on /tf is ``station`` (4x4)."""
        x, y, yaw = planar(self._base_in_odom())
        np.testing.assert_allclose([x, y], station[:2, 3], atol=5e-3)
        self.assertAlmostEqual(yaw, math.atan2(station[1, 0], station[0, 0]), delta=5e-3)

    def _base_in_odom(self) -> np.ndarray:
        """odom -> base_footprint from /tf (4x4), the newest after a wall second of publishing."""
        rospy.sleep(0.5)  # sim time: a few state messages after the last motion
        t = self.tf.lookup_transform(frames.ODOM, frames.BASE_FOOTPRINT, rospy.Time(0), rospy.Duration(10.0))
        q, p = t.transform.rotation, t.transform.translation
        return pose_from_quat([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])

    def _send(self, controller: str, trajectory: JointTrajectory):
        client = self.clients[controller]
        client.send_goal(FollowJointTrajectoryGoal(trajectory=trajectory))
        self.assertTrue(_wait(client), f"{controller}: no result")
        return client.get_result()

    def test_1_the_robot_drives_to_a_station_then_assembles(self):
        report = assemble(self.task, Settings(seed=1), RosBackend(self.task), progress=rospy.loginfo)
        self.assertTrue(report.success, report.message)
        moves = report.base["moves"]
        self.assertEqual(len(moves), 1, moves)
        self.assertEqual(moves[0]["step"], 0)
        self.assertGreater(moves[0]["drive_length_m"], 0.3)
        driven = report.steps[0].base_move
        self.assertIsNotNone(driven)
        # the exact collision query over the driven poses found no contact (the clearance is
        # FCL's distance estimate, which can read too far for a box pair, fcl#508: only reported)
        self.assertEqual(driven["sim_first_collision"], -1, driven["sim_min_clearance_m"])
        self.assertTrue(all(s.base_move is None for s in report.steps[1:]))
        for step in report.steps:
            self.assertTrue(step.executed, step.message)
        self._assert_at_goals()
        # the base stands where it was driven: the tf frame, the plan's station, the drive's end
        self._assert_base_at(report.base_plan.stations[-1].base_pose)
        np.testing.assert_allclose(planar(self._base_in_odom()), moves[0]["to"], atol=5e-3)

    def test_2_the_base_controller_measures_its_drive_and_tf_follows(self):
        self.assertTrue(rospy.ServiceProxy("/simulator/reset", Trigger)().success)
        x, y, yaw = planar(self._base_in_odom())
        np.testing.assert_allclose([x, y, yaw], [START[0], START[1], START[5]], atol=1e-6)
        result = self._send(
            "base", _trajectory(BASE_JOINTS, [(1.0, [x + 0.1, y, yaw]), (2.0, [x + 0.1, y + 0.1, yaw + 0.2])])
        )
        self.assertEqual(result.error_code, OK, result.error_string)
        track = msg_to_track(result.executed)
        self.assertGreater(len(track), 150)  # every 10 ms over 2 s
        np.testing.assert_allclose(track[0], [x, y, yaw], atol=1e-6)
        np.testing.assert_allclose(track[-1], [x + 0.1, y + 0.1, yaw + 0.2], atol=2e-3)
        np.testing.assert_allclose(planar(self._base_in_odom()), track[-1], atol=1e-6)

    def test_3_malformed_goals_are_refused_and_the_controllers_keep_serving(self):
        self.assertTrue(rospy.ServiceProxy("/simulator/reset", Trigger)().success)
        here = list(planar(self._base_in_odom()))
        bad = {
            "NaN": (
                "base",
                _trajectory(BASE_JOINTS, [(1.0, [math.nan, here[1], here[2]])]),
                INVALID_GOAL,
                "NaN",
            ),
            "arm joint": (
                "base",
                _trajectory(["r_shoulder_pan_joint"], [(1.0, [0.0])]),
                INVALID_JOINTS,
                "r_shoulder_pan_joint",
            ),
            "typo": (
                "base",
                _trajectory(["odom_x", "odom_yy"], [(1.0, [0.0, 0.0])]),
                INVALID_JOINTS,
                "odom_yy",
            ),
            "no joints": ("base", _trajectory([], []), INVALID_JOINTS, "(none)"),
            "width": ("base", _trajectory(BASE_JOINTS, [(1.0, here[:2])]), INVALID_GOAL, "expected 3 values"),
            "too fast": (
                "base",
                _trajectory(BASE_JOINTS[:1], [(0.5, [here[0] + 5.0])]),
                INVALID_GOAL,
                "linear speed",
            ),
            "torso base": ("torso", _trajectory(["odom_x"], [(1.0, [0.0])]), INVALID_JOINTS, "odom_x"),
            "torso high": ("torso", _trajectory([TORSO_JOINT], [(100.0, [0.5])]), INVALID_GOAL, "outside"),
        }
        for what, (controller, trajectory, code, text) in bad.items():
            result = self._send(controller, trajectory)
            self.assertEqual(result.error_code, code, f"{what}: {result.error_string}")
            self.assertIn(text, result.error_string, what)
            self.assertEqual(len(result.executed.points), 0, what)
        np.testing.assert_allclose(planar(self._base_in_odom()), here, atol=1e-6)  # nothing moved
        result = self._send("torso", _trajectory([TORSO_JOINT], [(1.0, [0.21])]))  # 0.2 -> 0.21 m
        self.assertEqual(result.error_code, OK, result.error_string)
        result = self._send("base", _trajectory(BASE_JOINTS[:1], [(1.0, [here[0] + 0.05])]))
        self.assertEqual(result.error_code, OK, result.error_string)
        np.testing.assert_allclose(planar(self._base_in_odom()), [here[0] + 0.05, *here[1:]], atol=2e-3)

    def test_4_a_leg_is_picked_driven_in_hand_and_placed(self):
        self._start_simulator(_one_side_table_leg())
        report = assemble(self.task, Settings(seed=1), RosBackend(self.task), progress=rospy.loginfo)
        self.assertTrue(report.success, report.message)
        self.assertEqual([s.part for s in report.steps], ["leg_far_right"] * 2)  # pick half, place half
        moves = report.base["moves"]
        self.assertEqual([m["step"] for m in moves], [0, 1])
        self.assertNotIn("holding", moves[0])
        self.assertEqual(moves[1]["holding"], "leg_far_right")  # driven 2 m with the leg in hand
        self.assertGreater(moves[1]["drive_length_m"], 1.5)
        for step in report.steps:
            self.assertTrue(step.executed, step.message)
            self.assertEqual(step.base_move["sim_first_collision"], -1, step.base_move["sim_min_clearance_m"])
        self.assertFalse(any(s.slipped for s in report.steps))
        self._assert_at_goals()
        self._assert_base_at(report.base_plan.stations[-1].base_pose)


if __name__ == "__main__":
    rostest.rosrun("pr2_assembly", "mobile_base_graph", MobileBaseGraph, sys.argv)
