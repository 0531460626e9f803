"""Simulator node handlers: FollowJointTrajectory goals and the services, each a job on the physics thread."""

from __future__ import annotations

import math
import threading

import numpy as np
import rospy

from pr2_assembly.model.errors import AssemblyError, ErrorCode, RequestError
from pr2_assembly.robot import robot_model
from pr2_assembly.ros.conversions import msg_to_trajectory, pose_to_msg, track_to_msg
from pr2_assembly.ros.responses import service_handler
from pr2_assembly.simulation import check_for, check_point_count


class Job:
    """A function to run on the physics thread, and its result for the waiting handler."""

    def __init__(self, fn, start_s: float = 0.0, group: str = ""):
        self.fn, self.start_s, self.group = fn, start_s, group
        self.done = threading.Event()
        self.result = self.error = None

    def finish(self, result=None, error=None) -> None:
        self.result, self.error = result, error
        self.done.set()


def advertise(node) -> None:
    """The node's ~services (kept here so the node module stays small)."""
    from pr2_assembly import srv

    handlers = {
        "command_gripper": (srv.CommandGripper, srv.CommandGripperResponse, _command_gripper),
        "get_part_poses": (srv.GetPartPoses, srv.GetPartPosesResponse, _get_part_poses),
        "run_until_settled": (srv.RunUntilSettled, srv.RunUntilSettledResponse, _run_until_settled),
        "evaluate": (srv.EvaluateParts, srv.EvaluatePartsResponse, _evaluate),
        "inject_fault": (srv.InjectFault, srv.InjectFaultResponse, _inject_fault),
        "unfasten_part": (srv.UnfastenPart, srv.UnfastenPartResponse, _unfasten_part),
    }
    node.services = []
    for name, (srv_type, response_cls, fn) in handlers.items():
        handler = service_handler(response_cls)(lambda req, f=fn, r=response_cls: f(node, req, r))
        node.services.append(rospy.Service(f"~{name}", srv_type, handler))


def _command_gripper(node, request, response_cls):
    command = request.command
    if command.arm not in ("right", "left"):
        raise RequestError(f"command.arm: expected 'right' or 'left', got {command.arm!r}")
    result = node.run(lambda sim: sim.command_gripper(command.arm, command.position, command.max_effort))
    held = node.run(lambda sim: sim.held_parts()).get(command.arm, "")
    return response_cls(
        position=result.position,
        holding=bool(held),
        held_part=held,
        success=True,
        message=f"{command.arm} gripper at {result.position * 1000:.1f} mm"
        + (f", holding {held}" if held else ""),
        error_code=0,
    )


def _get_part_poses(node, _request, response_cls):
    poses = node.run(lambda sim: sim.part_poses())
    return response_cls(
        parts=list(poses),
        poses=[pose_to_msg(p) for p in poses.values()],
        success=True,
        message=f"{len(poses)} parts",
        error_code=0,
    )


def _run_until_settled(node, request, response_cls):
    limit = request.max_duration_s or 2.0
    if not (math.isfinite(limit) and limit > 0):
        raise RequestError(f"max_duration_s: expected a positive duration, got {limit}")
    after = node.run(lambda sim: sim.run_until_settled(max_s=limit))
    settled = after < limit
    return response_cls(
        settled_after_s=after,
        settled=settled,
        success=True,
        message=f"settled after {after:.2f} s" if settled else f"still moving after {limit} s",
        error_code=0,
    )


def _evaluate(node, request, response_cls):
    from pr2_assembly.msg import PartResult

    # 0 (a field left unset) asks for the simulator's default, as the srv file says
    tolerances = tuple(t or None for t in (request.position_tolerance_m, request.orientation_tolerance_rad))
    msgs = [PartResult(**vars(r)) for r in node.run(lambda sim: sim.evaluate(*tolerances))]
    bad = [m.part for m in msgs if not m.success]
    message = f"out of tolerance: {', '.join(bad)}" if bad else f"all {len(msgs)} parts within tolerance"
    return response_cls(
        results=msgs,
        success=not bad,
        message=message,
        error_code=int(ErrorCode.OUT_OF_TOLERANCE if bad else ErrorCode.SUCCESS),
    )


def _inject_fault(node, request, response_cls):
    """A fault on purpose (``simulation.FaultSchedule``), applied on the physics thread."""
    from pr2_assembly.simulation import FaultSchedule

    r = request
    args = (r.kind, r.part, r.value, r.delay_s, r.seed, r.label)

    def schedule(sim):
        node.faults = getattr(node, "faults", None) or FaultSchedule()
        node.faults.attach(sim)
        return node.faults.schedule(*args)

    ok, message = node.run(schedule)
    rospy.loginfo("inject_fault %s: %s", r.label or r.kind, message)
    return response_cls(success=ok, message=message, error_code=0 if ok else int(ErrorCode.EXECUTION_FAILED))


def _unfasten_part(node, request, response_cls):
    """Undo a part's fastening (a recovery takes it off again, ``simulation.sim_fasten.unfasten``)."""
    partners = node.run(lambda sim: sim.unfasten(request.part))
    rospy.loginfo("unfasten_part %s: from %s", request.part, ", ".join(partners) or "nothing")
    message = (
        f"{request.part} unfastened from {', '.join(partners)}"
        if partners
        else f"{request.part} was not fastened"
    )
    return response_cls(partners=list(partners), success=True, message=message, error_code=0)


def _invalid(server, result_cls, code: int, text: str) -> None:
    rospy.logwarn("follow_joint_trajectory rejected: %s", text)
    server.set_aborted(result_cls(error_code=code, error_string=text), text)


def follow(node, side: str, goal) -> None:
    """Execute a FollowJointTrajectory goal at ``trajectory.header.stamp`` (zero: now)."""
    from pr2_assembly.msg import FollowJointTrajectoryResult as Result

    server = node.servers[side]
    arm_joints = set(robot_model.arm_joint_names(side))
    unknown = [n for n in goal.trajectory.joint_names if n not in arm_joints]
    if unknown or not goal.trajectory.joint_names:
        return _invalid(
            server, Result, Result.INVALID_JOINTS, f"joints not on the {side} arm: {unknown or '(none)'}"
        )
    try:
        check_point_count(len(goal.trajectory.points), node.sim.settings.max_trajectory_points)
        trajectory = msg_to_trajectory(goal.trajectory)
        node.run(lambda sim: check_for(sim, trajectory))
        start_s = _start_time(node, goal.trajectory.header.stamp.to_sec())
    except AssemblyError as exc:
        return _invalid(server, Result, Result.INVALID_GOAL, str(exc))
    job = Job(trajectory, start_s=start_s, group="trajectory")
    node.jobs.put(job)
    job.done.wait()
    if job.error is not None:
        return _invalid(server, Result, Result.INVALID_GOAL, str(job.error))
    _report(server, Result, job.result)


def _start_time(node, stamp_s: float) -> float:
    """The goal's start (node time, s); one further ahead than the duration limit would park it."""
    limit = node.sim.settings.max_trajectory_duration_s
    if stamp_s - node.now_s() > limit:
        raise RequestError(
            f"trajectory header.stamp: starts {stamp_s - node.now_s():.1f} s from now, more than the"
            f" simulator's max_trajectory_duration_s ({limit:g} s)",
            ErrorCode.LIMIT_VIOLATION,
        )
    return stamp_s


BASE_TRACK_PERIOD_S = 0.01  # simulation.sim_drive records the base pose every 10 ms of sim time


def follow_base(node, side: str, goal) -> None:
    """Execute a base or torso FollowJointTrajectory goal now: ``base`` takes some of odom_x,
    odom_y, odom_theta and torso_lift_joint, ``torso`` only torso_lift_joint; the arms hold their
    targets while the base carries them. The result carries the base poses measured."""
    from pr2_assembly.msg import FollowJointTrajectoryResult as Result
    from pr2_assembly.robot.base import BASE_JOINTS, TORSO_JOINT

    server = node.servers[side]
    joints = (TORSO_JOINT,) if side == "torso" else (*BASE_JOINTS, TORSO_JOINT)
    unknown = [n for n in goal.trajectory.joint_names if n not in joints]
    if unknown or not goal.trajectory.joint_names:
        text = f"joints not on the {side} controller (expected some of {list(joints)}): {unknown or '(none)'}"
        return _invalid(server, Result, Result.INVALID_JOINTS, text)
    try:
        check_point_count(len(goal.trajectory.points), node.sim.settings.max_trajectory_points)
        trajectory = msg_to_trajectory(goal.trajectory)
        result, track = node.run(lambda sim: sim.execute_base(trajectory))
    except AssemblyError as exc:
        return _invalid(server, Result, Result.INVALID_GOAL, str(exc))
    times = np.minimum(np.arange(len(track)) * BASE_TRACK_PERIOD_S, result.duration_s)
    _report(server, Result, result, executed=track_to_msg(track, times))


def _report(server, result_cls, result, **extra) -> None:
    fields = {
        "max_tracking_error_rad": result.max_tracking_error_rad,
        # only a slip has them: the arms ran to the end (a path-tolerance abort stopped them
        # mid-path, and the caller must not go on as if they had arrived)
        "slipped_parts": list(result.slipped_parts) if result.error_code == ErrorCode.SLIPPED else [],
        **extra,
    }
    if result.success:
        server.set_succeeded(result_cls(error_code=result_cls.SUCCESSFUL, error_string="", **fields))
    else:
        code = result_cls.PATH_TOLERANCE_VIOLATED
        server.set_aborted(result_cls(error_code=code, error_string=result.message, **fields), result.message)
