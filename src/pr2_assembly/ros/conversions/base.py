"""The mobile base: measured base tracks and base plans <-> messages."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from geometry_msgs.msg import Pose2D

from pr2_assembly.robot.base import BASE_JOINTS
from pr2_assembly.robot.robot_model import arm_joint_names
from pr2_assembly.ros.conversions.geometry import msg_to_pose, pose_to_msg
from pr2_assembly.ros.conversions.plans import (
    grasp_to_msg,
    joints_to_msg,
    msg_to_grasp,
    msg_to_joints,
    msg_to_step,
    step_to_msg,
    trajectory_to_msg,
)


def track_to_msg(track: np.ndarray, times: np.ndarray):
    """Base poses (M, 3) ``(x, y, yaw)`` measured at ``times`` (M,) s -> trajectory_msgs/JointTrajectory
    of the virtual joints odom_x, odom_y, odom_theta."""
    return trajectory_to_msg(SimpleNamespace(joint_names=BASE_JOINTS, times=times, positions=track))


def msg_to_track(msg) -> np.ndarray:
    """The base poses (M, 3) of a measured base trajectory (joints odom_x, odom_y, odom_theta)."""
    if not msg.points:
        return np.zeros((0, 3))
    columns = [list(msg.joint_names).index(n) for n in BASE_JOINTS]
    return np.array([[p.positions[c] for c in columns] for p in msg.points], dtype=float)


def base_plan_fields(plan) -> dict:
    """A BasePlan as the fields of a PlanBase response (stations, moves, the planned steps)."""
    return {
        "station_poses": [pose_to_msg(s.base_pose) for s in plan.stations],
        "station_torso_heights": [float(s.torso_height) for s in plan.stations],
        "moves": [_move_to_msg(m) for m in plan.moves],
        "planned_steps": [step_to_msg(s) for s in plan.steps],
        "min_clearance_m": float(plan.min_clearance_m),
        "start_clearance_m": float(plan.start_clearance_m),
        "failed_part": plan.failed_part,
        "planning_time_s": float(plan.planning_time_s),
        "success": bool(plan.success),
        "message": plan.message,
        "error_code": int(plan.error_code),
    }


def _move_to_msg(move):
    from pr2_assembly.msg import BaseMove

    msg = BaseMove(step=move.step, part=move.part, start=Pose2D(*move.start), end=Pose2D(*move.end))
    msg.torso_start_m, msg.torso_end_m = move.torso_start_m, move.torso_end_m
    msg.torso_duration_s, msg.min_clearance_m = move.torso_duration_s, move.min_clearance_m
    if move.trajectory is not None:
        drive = SimpleNamespace(joint_names=BASE_JOINTS, **vars(move.trajectory))
        msg.drive = trajectory_to_msg(drive)
        msg.waypoints = [Pose2D(*(float(v) for v in w)) for w in move.trajectory.waypoints]
    held = move.held
    if held is not None:
        msg.held_part, msg.held_label, msg.grasp_load = held.part, held.label, float(held.load)
        msg.held_grasps = [grasp_to_msg(held.part, s, g) for s, g in held.grasps.items()]
        names = {n: float(v) for s, q in held.arms.items() for n, v in zip(arm_joint_names(s), q)}
        msg.held_arms, msg.part_in_base = joints_to_msg(names), pose_to_msg(held.part_in_base)
    return msg


def msg_to_base_plan(response, task):
    """The BasePlan of a PlanBase response on ``task`` (a held part's mesh is the task's)."""
    from pr2_assembly import base_planning
    from pr2_assembly.model import RobotSetup
    from pr2_assembly.model.errors import ErrorCode

    stations = tuple(
        RobotSetup(msg_to_pose(p, f"station_poses[{k}]"), float(h))
        for k, (p, h) in enumerate(zip(response.station_poses, response.station_torso_heights))
    )
    return base_planning.BasePlan(
        response.success, response.message, ErrorCode(response.error_code), stations,
        tuple(_msg_to_move(m, task) for m in response.moves), response.min_clearance_m,
        response.failed_part, response.planning_time_s, response.start_clearance_m,
        tuple(msg_to_step(s, k) for k, s in enumerate(response.planned_steps)),
    )  # fmt: skip


def _msg_to_move(msg, task):
    from pr2_assembly import base_planning

    trajectory = None
    if msg.drive.points:
        times = np.array([p.time_from_start.to_sec() for p in msg.drive.points])
        positions = np.array([p.positions for p in msg.drive.points], dtype=float)
        velocities = np.array([p.velocities for p in msg.drive.points], dtype=float)
        waypoints = np.array([(w.x, w.y, w.theta) for w in msg.waypoints], dtype=float)
        trajectory = base_planning.BaseTrajectory(times, positions, velocities, waypoints)
    held = None
    if msg.held_part:
        grasps = {s: g for _, s, g in (msg_to_grasp(h, "held_grasps") for h in msg.held_grasps)}
        joints = msg_to_joints(msg.held_arms, "held_arms")
        arms = {s: np.array([joints[n] for n in arm_joint_names(s)]) for s in grasps}
        mesh = task.part(msg.held_part).mesh
        part_in_base = msg_to_pose(msg.part_in_base, "part_in_base")
        held = base_planning.HeldPart(
            msg.held_part, msg.held_label, grasps, arms, part_in_base, mesh, msg.grasp_load
        )
    start, end = ((p.x, p.y, p.theta) for p in (msg.start, msg.end))
    return base_planning.BaseMove(
        msg.step, msg.part, start, end, msg.torso_start_m, msg.torso_end_m, trajectory,
        msg.torso_duration_s, msg.min_clearance_m, held,
    )  # fmt: skip
