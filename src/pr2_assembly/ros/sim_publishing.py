"""What the simulator node publishes: /clock, /joint_states, part tf frames, scene markers."""

from __future__ import annotations

import numpy as np
import rospy
import tf2_ros
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from pr2_assembly.model import frames
from pr2_assembly.ros.conversions import transform_stamped
from pr2_assembly.ros.markers import goal_markers, mesh_marker, part_color, task_markers

_OWN_CLOCK = [False]


def own_clock() -> None:
    """Stop this node hearing its own /clock: it is the clock's source and sets its rospy time
    where it publishes (:meth:`SimPublisher.publish`), as gazebo_ros does in roscpp. Each message
    it heard back cost a socket read, a deserialisation and a wake-up of every thread sleeping
    on rospy time, on the physics thread's GIL (a sixth of the node's CPU in a profile)."""
    from rospy.impl import simtime

    subscriber = getattr(simtime, "_clock_sub", None)
    if subscriber is not None:  # /use_sim_time is set (else rospy runs on the wall clock)
        subscriber.unregister()
        simtime._clock_sub = None
        _OWN_CLOCK[0] = True


class SimPublisher:
    """Publishes the simulation state stamped with sim time."""

    def __init__(self, task):
        self.task = task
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
        if _OWN_CLOCK[0]:
            rospy.rostime._set_rostime(stamp)  # the clock source sets its own time (own_clock)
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
