"""The pipeline backend that goes through the ROS graph: planner services, simulator actions/services.

Two-arm segments send both FollowJointTrajectory goals with the same ``header.stamp`` (a little in
the future), so the simulator starts them on the same physics step; a one-arm goal has a zero
stamp (start now, as for control_msgs). Every call and action wait has a wall-clock deadline
(planners: from their budgets; motions: from their duration) and watches the serving node
(:mod:`graph_watch`): a node that dies or hangs raises :class:`NodeLostError` naming it, which
ends the run with a report.

A base that must move (issue 16): the task planner node's ``~plan_base`` gives the stations and
drives (the pipeline re-plans a held drive in process when the arm planner holds the part
otherwise than base planning assumed); each station's object and arm planning goes to the
planner nodes with the task seen from that station (``StationView``: robot setup, parts where
the earlier steps left them, the grasp a carried part is held by; the arm state a
pick-drive-place split starts from); the drives go to the simulator's
``base_controller/follow_joint_trajectory``, whose result has the base poses measured.
"""

from __future__ import annotations

import actionlib
import numpy as np
import rospy
from actionlib import SimpleGoalState
from visualization_msgs.msg import MarkerArray

from pr2_assembly.arm_planning import CALL_BUDGET_S, ArmPlan
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode, NodeLostError
from pr2_assembly.model.plan_types import ObjectPlan, TaskPlan
from pr2_assembly.ros import planner_calls
from pr2_assembly.ros.conversions import (
    msg_to_base_plan,
    msg_to_pose,
    msg_to_step,
    msg_to_track,
    trajectory_to_msg,
)
from pr2_assembly.ros.graph_watch import call_service, node_of, run_watched, wait_until
from pr2_assembly.ros.markers import path_markers
from pr2_assembly.ros.simulator_node import BASE_CONTROLLERS, CONTROLLERS

SERVICE_WAIT_S = 60.0
START_DELAY_S = 0.3  # sim seconds between sending two arms' goals and their common start (paced
# at real time: a single-arm goal starts at once, as waiting for it cost 1.2 s a step in the demo)
SIMULATOR = "/simulator"
BASE_CALL_S = 1200.0  # base planning has no call budget: tall_shelf takes 150 to 180 s under load
TASK_CALL_S = 120.0  # the verified order of the bookshelf takes ~0.01 s; sweeps of a big task more
SIM_CALL_S = 60.0  # a simulator service (gripper, settle up to 2 sim s, poses, evaluation, reset)
# wall time of a motion lasting d sim seconds: at most MARGIN + SLOWDOWN d (the simulator runs as
# fast as it can, slower than real time on a loaded machine)
MOTION_MARGIN_S, MOTION_SLOWDOWN = 30.0, 5.0


def planner_timeout(budget_s: float) -> float:
    """Wall seconds to wait for a planner whose work budget is ``budget_s``: its wall cap and a minute."""
    return work_clock.cap_for(budget_s) + 60.0


def planner_call(proxy, timeout_s: float, **request):
    """A planner node's response, waited for at most ``timeout_s`` and never past the caller's
    wall caps (``--time-limit``, a replan's time left: they are set here in the client, where no
    planner code checks them). A cap that passes while waiting raises WallCapError, not a lost
    node: the node is still working, the run is out of time."""
    left = work_clock.cap_left_s()
    if left >= timeout_s:
        response = call_service(proxy, timeout_s, **request)
    else:
        try:
            response = call_service(proxy, max(left, 0.0), **request)
        except NodeLostError:
            work_clock.check_wall()  # raises when the cap passed: the wait ended for it
            raise
    work_clock.check_wall()
    return response


class RosBackend:
    """Pipeline backend over ROS (step images come from :mod:`pr2_assembly.pipeline.step_images`)."""

    def __init__(self, task):
        from pr2_assembly import srv
        from pr2_assembly.msg import FollowJointTrajectoryAction

        if not rospy.core.is_initialized():  # Ctrl-C stays a KeyboardInterrupt (rospy's handler eats it)
            rospy.init_node("assemble", anonymous=False, disable_signals=True)
        self.task, self.task_dir = task, str(task.root.resolve())
        self.proxies = {
            name: self._proxy(name, cls)
            for name, cls in (
                ("/task_planner/plan_task", srv.PlanTask),
                ("/task_planner/plan_base", srv.PlanBase),
                ("/object_planner/plan_object_paths", srv.PlanObjectPaths),
                ("/arm_planner/plan_arm_motion", srv.PlanArmMotion),
                ("/simulator/command_gripper", srv.CommandGripper),
                ("/simulator/get_part_poses", srv.GetPartPoses),
                ("/simulator/run_until_settled", srv.RunUntilSettled),
                ("/simulator/evaluate", srv.EvaluateParts),
            )
        }
        from std_srvs.srv import Trigger

        self.proxies["/simulator/reset"] = self._proxy("/simulator/reset", Trigger)
        controllers = {**CONTROLLERS, "base": BASE_CONTROLLERS["base"]}
        self.controllers = {  # action clients: right, left, base
            side: actionlib.SimpleActionClient(f"{ns}/follow_joint_trajectory", FollowJointTrajectoryAction)
            for side, ns in controllers.items()
        }
        for side, client in self.controllers.items():
            what = f"{controllers[side]}/follow_joint_trajectory"
            up = run_watched(lambda c=client: c.wait_for_server(rospy.Duration(SERVICE_WAIT_S)), SIMULATOR,
                             what, SERVICE_WAIT_S)  # fmt: skip
            if not up:
                raise NodeLostError(SIMULATOR, what, f"no action server within {SERVICE_WAIT_S:.0f} s")
        self.paths_pub = rospy.Publisher("/assemble/paths", MarkerArray, queue_size=1, latch=True)

    @staticmethod
    def _proxy(name, cls):
        try:
            rospy.wait_for_service(name, timeout=SERVICE_WAIT_S)  # wall clock
        except rospy.ROSException:
            raise NodeLostError(
                node_of(name), name, f"not advertised within {SERVICE_WAIT_S:.0f} s"
            ) from None
        return rospy.ServiceProxy(name, cls)

    # ------------------------------------------------------------------ planning
    def plan_task(self, method: str, budget_s: float = 0.0) -> TaskPlan:
        r = planner_call(
            self.proxies["/task_planner/plan_task"],
            max(TASK_CALL_S, planner_timeout(budget_s)),
            task_dir=self.task_dir,
            method=method,
            time_budget_s=budget_s,
        )
        planner_calls.raise_wall_cap(r)
        steps = tuple(msg_to_step(s, i) for i, s in enumerate(r.steps))
        return TaskPlan(
            r.success,
            r.message,
            ErrorCode(r.error_code),
            steps,
            method,
            r.heuristic_feasible,
            tuple(r.notes),
            r.planning_time_s,
        )

    def plan_base(self, steps, seed: int, budget_s: float):
        """Stations and drives from the task planner node's ``~plan_base`` (``budget_s``: per drive)."""
        request = planner_calls.base_request(self.task_dir, steps, seed, budget_s)
        response = planner_call(self.proxies["/task_planner/plan_base"], BASE_CALL_S, **request)
        planner_calls.raise_wall_cap(response)
        return msg_to_base_plan(response, self.task)

    def plan_object_paths(
        self, task, steps, planner: str, seed: int, budget_s: float, *, turn_threads: bool = False
    ) -> ObjectPlan:
        """``task``: a station's view of this task (``pipeline.stations``), or :attr:`task` itself."""
        request = planner_calls.object_request(
            self.task, self.task_dir, steps, planner, seed, budget_s, self._station(task), turn_threads
        )
        proxy = self.proxies["/object_planner/plan_object_paths"]
        plan = planner_calls.object_plan(planner_call(proxy, planner_timeout(budget_s), **request))
        if plan.paths:
            self.paths_pub.publish(path_markers(plan.paths, rospy.Time.now()))
        return plan

    def plan_arm_motion(
        self, task, steps, paths, seed: int, vel: float, acc: float, *, held=None, start_q=None,
        hold_last: bool = False, call_budget_s: float = 0.0,
    ) -> ArmPlan:  # fmt: skip
        """``task``: as for :meth:`plan_object_paths`; ``held`` (side -> Grasp) with ``start_q``
        (joint -> rad): the first step's part is in hand; ``hold_last``: the last step ends
        holding its part; ``call_budget_s``: the node's call budget for this call (0: its own)."""
        budget = call_budget_s or self.arm_call_budget_s
        options = {"held": held, "start_q": start_q, "hold_last": hold_last, "call_budget_s": call_budget_s}
        request = planner_calls.arm_request(
            self.task, self.task_dir, steps, paths, seed, (vel, acc), self._station(task), **options
        )
        proxy = self.proxies["/arm_planner/plan_arm_motion"]
        return planner_calls.arm_plan(planner_call(proxy, planner_timeout(budget), **request))

    @property
    def arm_call_budget_s(self) -> float:
        """The arm planner node's own call budget (s, its ``~call_budget_s``)."""
        return float(rospy.get_param("/arm_planner/call_budget_s", CALL_BUDGET_S))

    def _station(self, task):
        """The view to send: None (an empty StationView, the node plans the task as it loads it
        from ``task_dir``) for the task itself, else the station's view."""
        return None if task is self.task else task

    # ------------------------------------------------------------------ execution
    def _sim(self, service: str, **request):
        return call_service(self.proxies[f"{SIMULATOR}/{service}"], SIM_CALL_S, **request)

    def reset(self) -> None:
        self._sim("reset")

    def execute_motion(self, motion) -> tuple[bool, str, tuple[str, ...]]:
        """Each segment: gripper commands, then all its arms' trajectories from one start stamp."""
        from pr2_assembly.msg import FollowJointTrajectoryGoal, GripperCommand

        for segment in motion.segments:
            if segment.kind == "unfasten":  # a recovery takes a fastened part off again
                undone = self._unfasten(motion.part)
                if not undone.success:  # carried on, the part would drag what it is fixed to
                    return False, f"unfasten: {undone.message}", ()
            for g in segment.gripper:
                command = GripperCommand(arm=g.side, position=g.position_m, max_effort=g.max_effort_n)
                self._sim("command_gripper", command=command)
            per_arm = segment.per_arm()
            if not per_arm:
                continue
            # a zero stamp starts at once; only goals that must start together wait for a stamp
            start = (
                rospy.Time.now() + rospy.Duration.from_sec(START_DELAY_S)
                if len(per_arm) > 1
                else rospy.Time()
            )
            for side, traj in per_arm.items():
                self.controllers[side].send_goal(
                    FollowJointTrajectoryGoal(trajectory=trajectory_to_msg(traj, start))
                )
            slipped, failures = set(), []
            duration_s = START_DELAY_S + max(float(t.times[-1]) for t in per_arm.values())
            for side in per_arm:
                result = self._wait_result(side, f"{segment.kind} ({side} arm)", duration_s)
                slipped.update(result.slipped_parts if result else ())
                if result is None or result.error_code != 0:
                    failures.append(f"{side}: {result.error_string if result else 'no result'}")
            if failures:
                return False, f"{segment.kind}: {'; '.join(failures)}", tuple(sorted(slipped))
        return True, "executed", ()

    def execute_base(self, request) -> tuple[bool, str, np.ndarray]:
        """Drive the base and torso (``base_controller``); the base poses (M, 3) it went through."""
        from pr2_assembly.msg import FollowJointTrajectoryGoal

        self.controllers["base"].send_goal(FollowJointTrajectoryGoal(trajectory=trajectory_to_msg(request)))
        result = self._wait_result("base", "base drive", float(request.times[-1]))
        if result is None:
            return False, "base: no result", np.zeros((0, 3))
        track = msg_to_track(result.executed)
        if result.error_code in (result.INVALID_GOAL, result.INVALID_JOINTS):  # nothing has moved
            return False, f"base: rejected by the simulator: {result.error_string}", track
        if result.error_code != result.SUCCESSFUL:  # driven, but a held part slipped (as in process)
            return False, result.error_string, track
        return True, "executed", track

    def _wait_result(self, side: str, what: str, duration_s: float):
        """The goal's result, waited for on the wall clock (sim time stops with the simulator)."""
        client = self.controllers[side]
        try:
            wait_until(lambda: client.simple_state == SimpleGoalState.DONE, SIMULATOR, what,
                       MOTION_MARGIN_S + MOTION_SLOWDOWN * duration_s)  # fmt: skip
        except NodeLostError:
            client.cancel_all_goals()  # a hung simulator must not run it later
            raise
        return client.get_result()

    def settle(self) -> None:
        self._sim("run_until_settled", max_duration_s=2.0)

    def fastened_to(self, part: str) -> tuple[str, ...]:
        """The parts the simulator fixed ``part`` to (its ``evaluate`` service reports them)."""
        r = self._sim("evaluate", position_tolerance_m=0.0, orientation_tolerance_rad=0.0)
        return next((tuple(m.fastened_to) for m in r.results if m.part == part), ())

    def inject_fault(self, kind: str, part: str, value: float, delay_s: float, seed: int, label: str = ""):
        """The simulator node's ``~inject_fault`` (tests, bench recover); (ok, message)."""
        fields = dict(kind=kind, part=part, value=value, delay_s=delay_s, seed=seed, label=label)
        name = f"{SIMULATOR}/inject_fault"
        if name not in self.proxies:  # asked for only by a run with faults
            from pr2_assembly import srv

            self.proxies[name] = self._proxy(name, srv.InjectFault)
        r = self._sim("inject_fault", **fields)
        return r.success, r.message

    def _unfasten(self, part: str):
        """The simulator node's ``~unfasten_part`` response (``partners``: what ``part`` was
        fastened to); its proxy is made when a recovery first takes a part off again."""
        name = f"{SIMULATOR}/unfasten_part"
        if name not in self.proxies:
            from pr2_assembly import srv

            self.proxies[name] = self._proxy(name, srv.UnfastenPart)
        return self._sim("unfasten_part", part=part)

    def part_poses(self) -> dict:
        r = self._sim("get_part_poses")
        return {name: msg_to_pose(p) for name, p in zip(r.parts, r.poses)}

    def evaluate(self, position_tolerance_m: float, orientation_tolerance_rad: float) -> list:
        r = self._sim(
            "evaluate",
            position_tolerance_m=position_tolerance_m,
            orientation_tolerance_rad=orientation_tolerance_rad,
        )
        keys = ("part", "position_error_m", "orientation_error_rad", "slipped", "fell", "success")
        return [{k: getattr(m, k) for k in keys} for m in r.results]
