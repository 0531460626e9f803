"""simulator node: the ODE world standing in for Gazebo.

Interfaces (like a PR2 in Gazebo): ``r_arm_controller/follow_joint_trajectory`` and
``l_arm_controller/follow_joint_trajectory`` (pr2_assembly/FollowJointTrajectory, mirroring
control_msgs; ``trajectory.header.stamp`` is the start time, so two goals with one stamp run
together), ``base_controller/follow_joint_trajectory`` (virtual joints odom_x, odom_y,
odom_theta and torso_lift_joint; run at once; the result has the base poses measured),
``torso_controller/follow_joint_trajectory`` (torso_lift_joint), ``~command_gripper``, ``~reset``
(std_srvs/Trigger), ``~get_part_poses``, ``~run_until_settled``, ``~evaluate``; publishes
/clock, /joint_states, tf (odom -> base_footprint, part frames) and markers.
All ODE access happens on one physics thread; handlers hand it jobs and wait.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass

import actionlib
import rospy
from std_srvs.srv import Trigger, TriggerResponse

from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.ros import sim_services
from pr2_assembly.ros.node_utils import bridge_logging, settings_from_params
from pr2_assembly.ros.sim_clock import SimClock
from pr2_assembly.ros.sim_publishing import PublishThrottle, SimPublisher
from pr2_assembly.ros.sim_services import Job
from pr2_assembly.simulation import SimSettings, Simulation

CONTROLLERS = {"right": "r_arm_controller", "left": "l_arm_controller"}
BASE_CONTROLLERS = {"base": "base_controller", "torso": "torso_controller"}
"""base: odom_x, odom_y, odom_theta (and torso_lift_joint, to drive and lift in one goal); torso:
torso_lift_joint, as a PR2's ``torso_controller``."""


@dataclass(frozen=True)
class Settings:
    """~params: task folder, real-time factor (0 = as fast as possible while executing), rates (Hz
    of sim time): /clock always at ``publish_rate_hz``; joint states and part frames at it while
    someone listens to /tf (rviz, a tf listener), else at ``unwatched_rate_hz`` (nobody reads
    them then, and every message costs the physics thread time); never more often than every
    ``min_publish_interval_s`` of wall time (at 10x real time 25 Hz of sim time were 250
    messages a wall second to every node on sim time); the largest FollowJointTrajectory goal
    taken (s from its start, points)."""

    task: str = "worlds/table"
    real_time_factor: float = 0.0
    publish_rate_hz: float = 25.0
    unwatched_rate_hz: float = 2.0
    min_publish_interval_s: float = 0.02
    max_trajectory_duration_s: float = SimSettings.max_trajectory_duration_s
    max_trajectory_points: int = SimSettings.max_trajectory_points


class JobQueue(queue.Queue):
    """The physics thread's job queue; ``arrived`` is set on every put, so an idle physics loop
    that waits for real time to catch up wakes for a request at once instead of after its tick."""

    def __init__(self):
        super().__init__()
        self.arrived = threading.Event()

    def put(self, item, block: bool = True, timeout: float | None = None) -> None:
        super().put(item, block, timeout)
        self.arrived.set()


class SimulatorNode:
    def __init__(self, settings: Settings, clock: SimClock):
        self.settings = settings
        self.task = load_task(resolve_task_folder(settings.task))
        limits = {k: getattr(settings, k) for k in ("max_trajectory_duration_s", "max_trajectory_points")}
        self.sim = Simulation(self.task, SimSettings(**limits))
        self.sim.observer_period_s = 1.0 / settings.publish_rate_hz
        self.publisher = SimPublisher(self.task, clock)
        self.sim.observer = self._observe
        rates = (settings.publish_rate_hz, settings.unwatched_rate_hz, settings.min_publish_interval_s)
        self.throttle = PublishThrottle(*rates)
        self.jobs = JobQueue()
        self.trajectories: list[Job] = []  # goals waiting for their start time
        self.clock_offset_s = 0.0
        self._wall_start, self._sim_start = time.monotonic(), 0.0
        self.publisher.publish(self)
        self.publisher.latch_scene(rospy.Time.from_sec(self.now_s()))
        self.servers = {side: self._action_server(side) for side in CONTROLLERS}
        self.servers.update({side: self._action_server(side) for side in BASE_CONTROLLERS})
        sim_services.advertise(self)
        rospy.Service("~reset", Trigger, self._reset)
        threading.Thread(target=self._physics_loop, name="physics", daemon=True).start()

    # ---------------------------------------------------------------- physics thread
    def run(self, fn, timeout_s: float = 600.0):
        """Run ``fn(sim)`` on the physics thread and return its result (re-raises its error)."""
        job = Job(fn)
        self.jobs.put(job)
        if not job.done.wait(timeout_s):
            raise AssemblyError("simulator busy: timed out", ErrorCode.TIMEOUT)
        if job.error is not None:
            raise job.error
        return job.result

    def _physics_loop(self) -> None:
        try:
            while not rospy.is_shutdown():
                self._physics_turn()
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise
            # shutting down: rospy closed the publishers under a physics step; nothing to publish

    def _physics_turn(self) -> None:
        self._take_jobs()
        due = [j for j in self.trajectories if j.start_s <= self.now_s() + 1e-9]
        if due:
            self.trajectories = [j for j in self.trajectories if j not in due]
            self._execute_together(due)
        else:
            self._idle()

    def _take_jobs(self) -> None:
        while True:
            try:
                job = self.jobs.get_nowait()
            except queue.Empty:
                return
            if job.group == "trajectory":
                self.trajectories.append(job)
                continue
            try:
                job.finish(job.fn(self.sim))
            except Exception as exc:  # handed back to the waiting handler
                job.finish(error=exc)

    def _execute_together(self, jobs: list[Job]) -> None:
        try:
            result = self.sim.execute_many([j.fn for j in jobs])
            for job in jobs:
                job.finish(result)
        except Exception as exc:
            for job in jobs:
                job.finish(error=exc)
        self._resync()

    def _idle(self) -> None:
        steps = max(1, round(1.0 / (self.settings.publish_rate_hz * self.sim.settings.step_s)))
        self.sim.step(steps)
        factor = max(self.settings.real_time_factor, 1.0) if self.settings.real_time_factor else 1.0
        ahead = (self.sim.time_s - self._sim_start) / factor - (time.monotonic() - self._wall_start)
        if ahead > 0:
            self.jobs.arrived.clear()
            if self.jobs.empty() and self.jobs.arrived.wait(ahead):
                self._resync()  # a request came: serve it now, pace again from here
        elif ahead < -0.5:
            self._resync()

    def _observe(self, _sim) -> None:
        if self.settings.real_time_factor > 0:
            self._pace(self.settings.real_time_factor)
        if not self.throttle.due(time.monotonic()):
            return  # running faster than real time: nobody needs more than this many a wall second
        watched = self.publisher.tf.pub_tf.get_num_connections() > 0
        self.publisher.publish(self, state=self.throttle.with_state(watched))

    def _pace(self, factor: float) -> None:
        ahead = (self.sim.time_s - self._sim_start) / factor - (time.monotonic() - self._wall_start)
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -0.5:
            self._resync()

    def _resync(self) -> None:
        self._wall_start, self._sim_start = time.monotonic(), self.sim.time_s

    def now_s(self) -> float:
        """Node time (s): sim time plus the time of earlier runs, so /clock never goes back on reset."""
        return self.clock_offset_s + self.sim.time_s

    def _reset_world(self, sim) -> None:
        self.clock_offset_s += sim.time_s
        sim.reset()
        self.publisher.publish(self)
        self._resync()

    # ---------------------------------------------------------------- interfaces
    def _action_server(self, side: str):
        from pr2_assembly.msg import FollowJointTrajectoryAction

        controller = BASE_CONTROLLERS.get(side) or CONTROLLERS[side]
        follow = sim_services.follow_base if side in BASE_CONTROLLERS else sim_services.follow
        server = actionlib.SimpleActionServer(
            f"{controller}/follow_joint_trajectory",
            FollowJointTrajectoryAction,
            execute_cb=lambda goal: follow(self, side, goal),
            auto_start=False,
        )
        server.start()
        return server

    def _reset(self, _request):
        try:
            self.run(self._reset_world)
            return TriggerResponse(success=True, message=f"reset {self.task.name} to its initial state")
        except AssemblyError as exc:
            return TriggerResponse(success=False, message=str(exc))


def main() -> int:
    rospy.init_node("simulator")
    clock = SimClock.take_over()  # before anything sleeps on rospy time
    bridge_logging()
    node = SimulatorNode(settings_from_params(Settings), clock)
    rospy.loginfo("simulator: %s ready (%d parts)", node.task.name, len(node.task.parts))
    rospy.spin()
    return 0
