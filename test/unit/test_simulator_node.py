"""The simulator node's physics thread at shutdown (no ROS master: the loop alone)."""

from __future__ import annotations

import pytest
import rospy

from pr2_assembly.ros.simulator_node import SimulatorNode


def _node_whose_publishers_closed() -> SimulatorNode:
    node = SimulatorNode.__new__(SimulatorNode)  # the loop only: no master, no simulation

    def closed() -> None:
        raise rospy.ROSException("publish() to a closed topic")

    node._physics_turn = closed
    return node


def test_the_physics_thread_ends_quietly_when_shutdown_closes_its_topics(monkeypatch):
    """rospy closes the publishers under a physics step: the thread ends, no traceback."""
    flags = iter([False, True])  # running at the loop's check, shutting down when the step fails
    monkeypatch.setattr(rospy, "is_shutdown", lambda: next(flags))
    assert _node_whose_publishers_closed()._physics_loop() is None  # returned: no error escaped
    assert next(flags, "both read") == "both read"  # it stepped once, then saw the shutdown


def test_a_closed_topic_while_running_is_an_error(monkeypatch):
    monkeypatch.setattr(rospy, "is_shutdown", lambda: False)
    with pytest.raises(rospy.ROSException, match="closed topic"):
        _node_whose_publishers_closed()._physics_loop()
