"""The simulator's own clock (ros/sim_clock.py), the one user of rospy's private time API: no ROS
master; rospy's own modules, with a stand-in for the /clock subscriber init_node would make."""

from __future__ import annotations

import pytest
import rospy
from rospy import rostime
from rospy.impl import simtime

from pr2_assembly.ros.sim_clock import CLOCK_SUBSCRIBER, SimClock, SimClockError, check_rospy


class Subscriber:
    """Stands in for the rospy.topics.Subscriber that init_simtime makes under /use_sim_time."""

    def __init__(self):
        self.unregistered = False

    def unregister(self) -> None:
        self.unregistered = True


@pytest.fixture
def on_sim_time(monkeypatch):
    """rospy as init_node leaves it with /use_sim_time set: a /clock subscriber, time 0."""
    subscriber = Subscriber()
    monkeypatch.setattr(simtime, CLOCK_SUBSCRIBER, subscriber, raising=False)
    monkeypatch.setattr(rostime, "_rostime_current", rospy.Time(0, 0))
    return subscriber


def test_the_installed_rospy_has_the_names_the_shim_uses():
    check_rospy()


def test_on_sim_time_the_node_stops_hearing_clock_and_sets_its_own_time(on_sim_time):
    clock = SimClock.take_over()
    assert clock.owned and on_sim_time.unregistered
    assert getattr(simtime, CLOCK_SUBSCRIBER) is None
    clock.set(rospy.Time(12, 500))
    assert rostime._rostime_current == rospy.Time(12, 500)
    assert not rostime.is_wallclock()


def test_on_the_wall_clock_nothing_is_taken_over(monkeypatch):
    monkeypatch.setattr(simtime, CLOCK_SUBSCRIBER, None, raising=False)
    monkeypatch.setattr(rostime, "_rostime_current", None)
    clock = SimClock.take_over()
    assert not clock.owned
    clock.set(rospy.Time(7, 0))
    assert rostime.is_wallclock()  # the wall clock stays rospy's time


def _init_simtime_elsewhere():
    """An init_simtime that keeps its subscriber under another name."""
    global _clock_subscriber
    _clock_subscriber = None


@pytest.mark.parametrize(
    ("module", "name", "value", "says"),
    [
        (rostime, "_set_rostime", None, "rospy.rostime._set_rostime is gone"),
        (simtime, "init_simtime", _init_simtime_elsewhere, f"subscriber in {CLOCK_SUBSCRIBER}"),
    ],
)
def test_a_rospy_without_the_private_names_fails_loudly(monkeypatch, module, name, value, says):
    monkeypatch.setattr(module, name, value)
    with pytest.raises(SimClockError, match=says):
        SimClock.take_over()


def test_sim_time_without_the_subscriber_fails_loudly(monkeypatch):
    """On sim time, a subscriber rospy keeps elsewhere would still feed /clock back: refused."""
    monkeypatch.setattr(simtime, CLOCK_SUBSCRIBER, None, raising=False)
    monkeypatch.setattr(rostime, "_rostime_current", rospy.Time(3, 0))
    with pytest.raises(
        SimClockError, match=f"on sim time but rospy.impl.simtime.{CLOCK_SUBSCRIBER} is not set"
    ):
        SimClock.take_over()
