#!/usr/bin/env python3
"""rostest: the planner nodes advertise their services, answer good requests with real plans,
answer bad ones with success=false and a message naming the field, and keep serving."""

import sys
import unittest

import numpy as np
import rospy
import rostest
from pr2_assembly.msg import ErrorCodes, StationView
from pr2_assembly.srv import PlanArmMotion, PlanBase, PlanObjectPaths, PlanTask

TIMEOUT_S = 60.0


class PlannerServices(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("planner_services_test")
        names = {
            "task": "/task_planner/plan_task",
            "object": "/object_planner/plan_object_paths",
            "arm": "/arm_planner/plan_arm_motion",
            "base": "/task_planner/plan_base",
        }
        types = {"task": PlanTask, "object": PlanObjectPaths, "arm": PlanArmMotion, "base": PlanBase}
        cls.proxies = {}
        for key, name in names.items():
            rospy.wait_for_service(name, timeout=TIMEOUT_S)
            cls.proxies[key] = rospy.ServiceProxy(name, types[key])

    def test_task_then_objects_then_arms_on_three_blocks(self):
        task = self.proxies["task"](task_dir="worlds/three_blocks", method="verified")
        self.assertTrue(task.success, task.message)
        self.assertEqual([s.part for s in task.steps], ["block_a", "block_b", "block_c"])
        paths = self.proxies["object"](
            task_dir="worlds/three_blocks", steps=task.steps, planner="RRTConnect", seed=3
        )
        self.assertTrue(paths.success, paths.message)
        self.assertEqual(len(paths.paths), 3)
        for step, path in zip(task.steps, paths.paths):
            end = path.poses.poses[-1].position
            self.assertLess(
                np.linalg.norm(
                    [
                        end.x - step.target.position.x,
                        end.y - step.target.position.y,
                        end.z - step.target.position.z,
                    ]
                ),
                1e-6,
            )
        arms = self.proxies["arm"](
            task_dir="worlds/three_blocks",
            steps=task.steps,
            paths=paths.paths,
            seed=3,
            velocity_scaling=1.0,
            acceleration_scaling=1.0,
        )
        self.assertTrue(arms.success, arms.message)
        self.assertEqual(len(arms.motions), 3)
        carry = [seg for seg in arms.motions[0].segments if seg.kind == "carry"]
        self.assertTrue(carry and len(carry[0].trajectory.points) >= 2)

    def test_bad_requests_fail_cleanly_and_nodes_keep_serving(self):
        missing = self.proxies["task"](task_dir="worlds/no_such_world", method="")
        self.assertFalse(missing.success)
        self.assertEqual(missing.error_code, ErrorCodes.FILE_NOT_FOUND)
        self.assertIn("no_such_world", missing.message)
        bad_method = self.proxies["task"](task_dir="worlds/three_blocks", method="alphabetical")
        self.assertFalse(bad_method.success)
        self.assertIn("alphabetical", bad_method.message)
        good = self.proxies["task"](task_dir="worlds/three_blocks", method="heuristic")
        self.assertTrue(good.success, good.message)
        steps = good.steps
        steps[0].target.orientation.w = float("nan")
        broken = self.proxies["object"](task_dir="worlds/three_blocks", steps=steps, planner="", seed=0)
        self.assertFalse(broken.success)
        self.assertIn("steps[0].target", broken.message)
        unknown = self.proxies["object"](
            task_dir="worlds/three_blocks", steps=good.steps[1:], planner="Dijkstra"
        )
        self.assertFalse(unknown.success)
        self.assertIn("Dijkstra", unknown.message)
        no_paths = self.proxies["arm"](task_dir="worlds/three_blocks", steps=good.steps, paths=[], seed=0)
        self.assertFalse(no_paths.success)
        self.assertIn("paths", no_paths.message)
        again = self.proxies["task"](task_dir="worlds/table", method="")
        self.assertTrue(again.success, again.message)

    def test_plan_base_and_a_station_view(self):
        task = self.proxies["task"](task_dir="worlds/three_blocks", method="heuristic")
        base = self.proxies["base"](task_dir="worlds/three_blocks", steps=task.steps, seed=0)
        self.assertTrue(base.success, base.message)
        self.assertEqual(len(base.moves), 0)  # within reach from the start station
        self.assertEqual(len(base.station_poses), len(task.steps))
        self.assertEqual(list(base.station_torso_heights), [0.2] * len(task.steps))
        broken = self.proxies["base"](task_dir="worlds/no_such_world", steps=task.steps, seed=0)
        self.assertFalse(broken.success)
        self.assertEqual(broken.error_code, ErrorCodes.FILE_NOT_FOUND)
        station = StationView(base_pose=[base.station_poses[0]], torso_height=[0.9])
        tall = self.proxies["object"](task_dir="worlds/three_blocks", steps=task.steps, station=station)
        self.assertFalse(tall.success)
        self.assertIn("station.torso_height[0]", tall.message)
        station.torso_height = [0.25]  # a valid station: the paths are planned from it
        paths = self.proxies["object"](
            task_dir="worlds/three_blocks", steps=task.steps, seed=2, station=station
        )
        self.assertTrue(paths.success, paths.message)
        self.assertEqual(len(paths.paths), len(task.steps))


if __name__ == "__main__":
    rostest.rosrun("pr2_assembly", "planner_services", PlannerServices, sys.argv)
