"""What the simulator node publishes: /clock, /joint_states, part tf frames, scene markers."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import rospy
import tf2_ros
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from pr2_assembly.model import frames
from pr2_assembly.ros.conversions import transform_stamped
from pr2_assembly.ros.markers import goal_markers, mesh_marker, part_color, task_markers
from pr2_assembly.ros.sim_clock import SimClock


@dataclass
class PublishThrottle:
    """How often the physics thread publishes: at most once every ``min_interval_s`` of wall
    time (at 10x real time, 25 Hz of sim time were 250 messages a wall second to every node on
    sim time), and with the joint states and part frames only while someone listens to /tf,
    else one publication in ``rate_hz / unwatched_rate_hz`` (nobody reads them then)."""

    rate_hz: float
    unwatched_rate_hz: float
    min_interval_s: float
    published_at: float = -math.inf  # wall s (time.monotonic) of the last publication
    count: int = 0  # publications so far

    def due(self, now_s: float) -> bool:
        """Whether to publish at wall time ``now_s`` (s); counts the publication when it is."""
        if now_s - self.published_at < self.min_interval_s:
            return False
        self.published_at, self.count = now_s, self.count + 1
        return True

    def with_state(self, watched: bool) -> bool:
        """Whether the publication just counted carries joint states and part frames."""
        every = max(1, round(self.rate_hz / max(self.unwatched_rate_hz, 1e-3)))
        return watched or self.count % every == 0


class SimPublisher:
    """Publishes the simulation state stamped with sim time (``clock``: this node's, which
    :meth:`publish` sets where it sends /clock)."""

    def __init__(self, task, clock: SimClock):
        self.task, self.own_clock = task, clock
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.joints = rospy.Publisher("/joint_states", JointState, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster()
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        self.scene = rospy.Publisher("~scene_markers", MarkerArray, queue_size=1, latch=True)
        self.goals = rospy.Publisher("~goal_markers", MarkerArray, queue_size=1, latch=True)

    def latch_scene(self, stamp) -> None:
        """The odometry frame in the world (static tf: they coincide), obstacles, parts locked to
        their tf frames, goals. The base itself moves: ``odom -> base_footprint`` is in :meth:`publish`."""
        self.static_tf.sendTransform(transform_stamped(np.eye(4), frames.WORLD, frames.ODOM, stamp))
        scene = task_markers(self.task, {}, stamp)
        scene.markers = [m for m in scene.markers if m.ns == "obstacles"] + self._part_markers(stamp)
        self.scene.publish(scene)
        self.goals.publish(goal_markers(self.task, stamp))

    def _part_markers(self, stamp) -> list:
        markers = []
        for k, part in enumerate(self.task.parts):
            path = self.task.root.resolve() / part.mesh_file
            marker = mesh_marker("parts", k, path, np.eye(4), part_color(k), stamp)
            marker.header.frame_id = frames.part_frame(part.name)
            marker.frame_locked = True  # rviz re-reads the part's tf frame every frame
            markers.append(marker)
        return markers

    def publish(self, node, state: bool = True) -> None:
        """Clock and (with ``state``) joint states, the base (odom -> base_footprint) and part
        frames at the node's current time (physics thread only)."""
        sim = node.sim
        stamp = rospy.Time.from_sec(node.now_s())
        self.clock.publish(Clock(clock=stamp))
        self.own_clock.set(stamp)  # the clock's source sets its own time (it does not hear /clock)
        if not state:
            return
        positions = sim.joint_positions()
        velocities = sim.joint_velocities()
        state = JointState(
            name=list(positions),
            position=list(positions.values()),
            velocity=[velocities.get(n, 0.0) for n in positions],
        )
        state.header.stamp = stamp
        self.joints.publish(state)
        transforms = [transform_stamped(sim.base_pose(), frames.ODOM, frames.BASE_FOOTPRINT, stamp)]
        transforms += [
            transform_stamped(pose, frames.WORLD, frames.part_frame(name), stamp)
            for name, pose in sim.part_poses().items()
        ]
        self.tf.sendTransform(transforms)
