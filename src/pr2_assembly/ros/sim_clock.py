"""The simulator node as its own clock: the one place that uses rospy's private time API.

The simulator publishes /clock. rospy would also subscribe it to /clock (``/use_sim_time``), so
every message it sent came back: a socket read, a deserialisation and a wake-up of every thread
sleeping on rospy time, on the physics thread's GIL (a sixth of the node's CPU in a profile).
:meth:`SimClock.take_over` unregisters that subscriber and :meth:`SimClock.set` sets rospy's
time where the node publishes, as gazebo_ros does in roscpp. rospy has no public API for this,
so the names it relies on are checked first and a change in rospy fails at node start with
:class:`SimClockError`, not as a node whose time silently stops.
"""

from __future__ import annotations

from rospy import rostime
from rospy.impl import simtime

# rospy's private names used here: rospy.impl.simtime keeps its /clock subscriber in
# _clock_sub (set by init_simtime under /use_sim_time); rospy.rostime._set_rostime sets the time
CLOCK_SUBSCRIBER = "_clock_sub"
SET_TIME = "_set_rostime"


class SimClockError(RuntimeError):
    """rospy's private time API is not what this shim was written for."""


def check_rospy() -> None:
    """Raise :class:`SimClockError` if rospy no longer has the private names the shim uses."""
    if not callable(getattr(rostime, SET_TIME, None)):
        raise SimClockError(f"rospy changed: rospy.rostime.{SET_TIME} is gone; update ros/sim_clock.py")
    init = getattr(simtime, "init_simtime", None)
    if init is None or CLOCK_SUBSCRIBER not in init.__code__.co_names:
        raise SimClockError(
            f"rospy changed: rospy.impl.simtime.init_simtime no longer keeps its /clock subscriber"
            f" in {CLOCK_SUBSCRIBER}; update ros/sim_clock.py"
        )


class SimClock:
    """This node's rospy time; ``owned`` when the node sets it itself (it is on sim time)."""

    def __init__(self, owned: bool = False):
        self.owned = owned

    @classmethod
    def take_over(cls) -> SimClock:
        """Stop this node hearing /clock (after ``rospy.init_node``); owned if it was on sim time."""
        check_rospy()
        subscriber = getattr(simtime, CLOCK_SUBSCRIBER, None)
        if subscriber is None:
            if not rostime.is_wallclock():  # on sim time without the subscriber: rospy changed
                raise SimClockError(
                    f"rospy changed: on sim time but rospy.impl.simtime.{CLOCK_SUBSCRIBER} is not set;"
                    " update ros/sim_clock.py"
                )
            return cls(owned=False)  # no /use_sim_time: rospy runs on the wall clock
        subscriber.unregister()
        setattr(simtime, CLOCK_SUBSCRIBER, None)
        return cls(owned=True)

    def set(self, stamp) -> None:
        """Make ``stamp`` (rospy.Time) this node's time, when it owns its clock."""
        if self.owned:
            getattr(rostime, SET_TIME)(stamp)
