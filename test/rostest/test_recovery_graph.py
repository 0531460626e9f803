#!/usr/bin/env python3
"""rostest: a slip injected in the simulator node is seen by the orchestrator's monitoring,
replanned from the simulated state through the planner services, and recovered from."""

import sys
import unittest

import numpy as np
import rospy
import rostest
from pr2_assembly.srv import EvaluateParts, InjectFault
from std_srvs.srv import Trigger

from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.pipeline import Settings, assemble
from pr2_assembly.ros.ros_backend import RosBackend
from pr2_assembly.simulation import parse_faults


class RecoveryGraph(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("recovery_graph_test")
        for name in ("/task_planner/plan_task", "/arm_planner/plan_arm_motion", "/simulator/inject_fault"):
            rospy.wait_for_service(name, timeout=60.0)
        cls.task = load_task(resolve_task_folder("worlds/three_blocks"))

    def test_1_a_bad_fault_request_is_an_error_response(self):
        inject = rospy.ServiceProxy("/simulator/inject_fault", InjectFault)
        response = inject(kind="melt", part="block_a", value=0.0, delay_s=0.0, seed=0, label="")
        self.assertFalse(response.success)
        self.assertIn("unknown kind 'melt'", response.message)

    def test_2_a_slip_is_detected_and_recovered_over_ros(self):
        self.assertTrue(rospy.ServiceProxy("/simulator/reset", Trigger)().success)
        settings = Settings(seed=0, attempts=1, faults=parse_faults("slip@2"))
        report = assemble(self.task, settings, RosBackend(self.task), progress=rospy.loginfo)
        self.assertTrue(report.success, report.message)
        self.assertEqual([f["fault"] for f in report.faults if f["applied"]], ["slip@2"])
        kinds = [(e["event"], e["part"], e["step"]) for e in report.events]
        self.assertEqual(kinds, [("slipped", "block_b", 2)])
        self.assertEqual([r["outcome"] for r in report.recoveries], ["recovered"])
        self.assertEqual([s.part for s in report.steps], ["block_a", "block_b", "block_b", "block_c"])
        evaluation = rospy.ServiceProxy("/simulator/evaluate", EvaluateParts)(0.01, np.radians(3.0))
        self.assertTrue(evaluation.success, evaluation.message)


if __name__ == "__main__":
    rostest.rosrun("pr2_assembly", "recovery_graph", RecoveryGraph, sys.argv)
