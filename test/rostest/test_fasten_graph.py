#!/usr/bin/env python3
"""rostest: fasteners over the ROS path. screwed_table is assembled through the nodes; every
leg is reported fastened to the top in its step (the simulator's evaluate service carries
``fastened_to``), and the report written to disk says the same."""

import json
import sys
import tempfile
import unittest
from pathlib import Path

import rospy
import rostest
from pr2_assembly.srv import EvaluateParts

from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.pipeline import OutputFolder
from pr2_assembly.pipeline.report_io import plan_dict
from pr2_assembly.pipeline.stages import Settings, assemble
from pr2_assembly.ros.ros_backend import RosBackend

LEGS = ("leg_far_left", "leg_far_right", "leg_near_left", "leg_near_right")


class FastenGraph(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("fasten_graph_test")
        for name in ("/task_planner/plan_task", "/arm_planner/plan_arm_motion", "/simulator/evaluate"):
            rospy.wait_for_service(name, timeout=60.0)
        cls.task = load_task(resolve_task_folder("worlds/screwed_table"))

    def test_each_leg_step_reports_the_top_it_is_fastened_to(self):
        report = assemble(self.task, Settings(seed=0), RosBackend(self.task), progress=rospy.loginfo)
        self.assertTrue(report.success, report.message)
        by_part = {step.part: tuple(step.fastened_to) for step in report.steps}
        for leg in LEGS:
            self.assertEqual(by_part[leg], ("top",), leg)
        results = rospy.ServiceProxy("/simulator/evaluate", EvaluateParts)(0.0, 0.0).results
        top = next(r for r in results if r.part == "top")
        self.assertEqual(sorted(top.fastened_to), sorted(LEGS))
        with OutputFolder(Path(tempfile.mkdtemp()) / "out") as folder:
            written = folder.write_pair(plan_dict(report), report.as_dict())  # as assemble writes it
        steps = json.loads(Path(written).read_text())["steps"]
        fastened = {s["part"]: s["fastened_to"] for s in steps if s["part"] in LEGS}
        self.assertEqual(fastened, {leg: ["top"] for leg in LEGS})


if __name__ == "__main__":
    rostest.rosrun("pr2_assembly", "fasten_graph", FastenGraph, sys.argv)
