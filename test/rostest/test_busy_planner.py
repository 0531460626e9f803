#!/usr/bin/env python3
"""rostest: 100 concurrent object-planning calls to a node that runs 1 and queues 2. Every call
is answered (no reset, no exception): the admitted ones with paths, the rest at once with
success=false and BUSY; the node's peak memory stays bounded and it serves the next call."""

import statistics
import sys
import threading
import time
import unittest
import xmlrpc.client

import rosgraph
import rospy
import rostest
from pr2_assembly.msg import ErrorCodes
from pr2_assembly.srv import PlanObjectPaths, PlanTask

CALLS = 100
SERVICE = "/object_planner/plan_object_paths"
PEAK_LIMIT_KB = 1 << 20  # 1 GiB; one call of three_blocks needs about 200 MB


def node_peak_kb(node: str) -> int:
    """VmHWM (peak resident memory, kB) of a running node, read from /proc via its pid."""
    uri = rosgraph.Master("/busy_planner_test").lookupNode(node)
    _code, _msg, pid = xmlrpc.client.ServerProxy(uri).getPid("/busy_planner_test")
    with open(f"/proc/{pid}/status") as status:
        line = next(row for row in status if row.startswith("VmHWM:"))
    return int(line.split()[1])


class BusyPlanner(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("busy_planner_test")
        for name in ("/task_planner/plan_task", SERVICE):
            rospy.wait_for_service(name, timeout=60.0)
        task = rospy.ServiceProxy("/task_planner/plan_task", PlanTask)(task_dir="worlds/three_blocks")
        assert task.success, task.message
        cls.steps = task.steps

    def _call(self, seed: int):
        proxy = rospy.ServiceProxy(SERVICE, PlanObjectPaths)
        start = time.monotonic()
        response = proxy(task_dir="worlds/three_blocks", steps=self.steps, planner="RRTConnect", seed=seed)
        return response, time.monotonic() - start

    def test_a_burst_is_answered_with_paths_or_busy_and_the_node_keeps_serving(self):
        answers, errors = {}, {}
        barrier = threading.Barrier(CALLS)

        def run(k):
            barrier.wait()
            try:
                answers[k] = self._call(seed=k)
            except Exception as exc:  # a reset or a dropped response: what this test forbids
                errors[k] = f"{type(exc).__name__}: {exc}"

        threads = [threading.Thread(target=run, args=(k,)) for k in range(CALLS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=180.0)
        self.assertEqual(errors, {})
        self.assertEqual(len(answers), CALLS)
        planned = [t for r, t in answers.values() if r.success]
        busy = [(r, t) for r, t in answers.values() if not r.success]
        for response, _t in busy:
            self.assertEqual(response.error_code, ErrorCodes.BUSY, response.message)
            self.assertIn("busy", response.message)
            self.assertNotIn("\n", response.message)
        for response, _t in answers.values():
            if response.success:
                self.assertEqual(len(response.paths), len(self.steps))
        self.assertGreaterEqual(len(planned), 1)
        self.assertGreaterEqual(len(busy), CALLS // 2)  # 3 admitted at a time; plans take seconds
        self.assertLess(statistics.median(t for _r, t in busy), statistics.median(planned))
        peak_kb = node_peak_kb("/object_planner")
        print(
            f"burst of {CALLS}: {len(planned)} planned (median {statistics.median(planned):.2f} s),"
            f" {len(busy)} busy (median {statistics.median(t for _r, t in busy):.3f} s),"
            f" node peak {peak_kb / 1024:.0f} MB",
            flush=True,
        )
        self.assertLess(peak_kb, PEAK_LIMIT_KB)
        after, _t = self._call(seed=1)
        self.assertTrue(after.success, after.message)


if __name__ == "__main__":
    rostest.rosrun("pr2_assembly", "busy_planner", BusyPlanner, sys.argv)
