"""The simulator node's publish throttle (ros/sim_publishing.PublishThrottle): how many messages
leave the physics thread a wall second, and which carry joint states and part frames."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pr2_assembly.ros import simulator_node
from pr2_assembly.ros.sim_publishing import PublishThrottle
from pr2_assembly.ros.simulator_node import Settings, SimulatorNode

TICK_S = 1.0 / 256.0  # the physics thread's observer calls, in wall seconds (exact in binary)


def _run(throttle: PublishThrottle, ticks: int, watched: bool) -> tuple[int, int]:
    """(publications, those with state) over ``ticks`` observer calls TICK_S apart."""
    sent = with_state = 0
    for k in range(ticks):
        if throttle.due(k * TICK_S):
            sent += 1
            with_state += throttle.with_state(watched)
    return sent, with_state


@pytest.mark.parametrize(
    ("min_interval_s", "watched", "sent", "with_state"),
    [
        (1.0 / 32.0, True, 32, 32),  # at most 32 a wall second; everything while /tf is watched
        (1.0 / 32.0, False, 32, 2),  # unwatched: one in round(25 / 2) = 12 carries the state
        (0.0, False, 256, 21),  # no wall-time limit: every call publishes /clock
    ],
)
def test_publications_a_wall_second(min_interval_s, watched, sent, with_state):
    throttle = PublishThrottle(rate_hz=25.0, unwatched_rate_hz=2.0, min_interval_s=min_interval_s)
    assert _run(throttle, 256, watched) == (sent, with_state)


def test_a_call_within_the_interval_is_not_counted():
    throttle = PublishThrottle(rate_hz=25.0, unwatched_rate_hz=2.0, min_interval_s=1.0 / 32.0)
    assert throttle.due(100.0) and throttle.count == 1
    assert not throttle.due(100.0 + 1.0 / 64.0) and throttle.count == 1
    assert throttle.due(100.0 + 1.0 / 32.0) and throttle.count == 2


class Publisher:
    """The node's SimPublisher as the throttle sees it: /tf listeners, and what was published."""

    def __init__(self, listeners: int):
        self.tf = SimpleNamespace(pub_tf=SimpleNamespace(get_num_connections=lambda: listeners))
        self.sent: list[bool] = []

    def publish(self, _node, state: bool = True) -> None:
        self.sent.append(state)


@pytest.mark.parametrize(("listeners", "with_state"), [(0, 2), (1, 32)])
def test_the_node_publishes_through_its_throttle(monkeypatch, listeners, with_state):
    """The physics thread's observer: 256 calls in a wall second, the node's default settings."""
    node = SimulatorNode.__new__(SimulatorNode)  # the observer only: no master, no simulation
    node.settings = Settings(min_publish_interval_s=1.0 / 32.0)
    rates = (
        node.settings.publish_rate_hz,
        node.settings.unwatched_rate_hz,
        node.settings.min_publish_interval_s,
    )
    node.throttle, node.publisher = PublishThrottle(*rates), Publisher(listeners)
    clock = iter(k * TICK_S for k in range(256))
    monkeypatch.setattr(simulator_node.time, "monotonic", lambda: next(clock))
    for _ in range(256):
        node._observe(None)
    assert (len(node.publisher.sent), sum(node.publisher.sent)) == (32, with_state)
