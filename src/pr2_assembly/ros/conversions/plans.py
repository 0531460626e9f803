"""Steps, part paths, joint trajectories, arm motions, joint positions, grasps <-> messages."""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.ros.conversions.geometry import (
    msg_to_pose,
    msg_to_vector,
    pose_to_msg,
    poses_to_pose_array,
    vector_to_msg,
)


def step_to_msg(step: Step):
    """Step -> pr2_assembly/TaskStep."""
    from pr2_assembly.msg import TaskStep

    return TaskStep(
        part=step.part,
        stage=step.stage,
        start=pose_to_msg(step.start),
        target=pose_to_msg(step.target),
        depart=vector_to_msg(step.depart),
        approach=vector_to_msg(step.approach),
        reason=step.reason,
    )


def msg_to_step(msg, index: int) -> Step:
    """pr2_assembly/TaskStep -> Step (validated; errors name ``steps[i].field``)."""
    where = f"steps[{index}]"
    if msg.stage not in ("prepare", "build"):
        raise RequestError(f"{where}.stage: expected 'prepare' or 'build', got {msg.stage!r}")
    return Step(
        part=msg.part,
        stage=msg.stage,
        start=msg_to_pose(msg.start, f"{where}.start"),
        target=msg_to_pose(msg.target, f"{where}.target"),
        depart=msg_to_vector(msg.depart, f"{where}.depart"),
        approach=msg_to_vector(msg.approach, f"{where}.approach"),
        reason=msg.reason,
    )


def path_to_msg(path: PartPath):
    """PartPath -> pr2_assembly/PartPath."""
    from pr2_assembly.msg import PartPath as PartPathMsg

    return PartPathMsg(
        part=path.part,
        poses=poses_to_pose_array(path.poses),
        phases=list(path.phases),
        length_m=path.length_m,
        rotation_rad=path.rotation_rad,
        straight_length_m=path.straight_length_m,
        straight_rotation_rad=path.straight_rotation_rad,
        planner=path.planner,
        planning_time_s=path.planning_time_s,
    )


def msg_to_path(msg, index: int) -> PartPath:
    """pr2_assembly/PartPath -> PartPath (validated)."""
    where = f"paths[{index}]"
    poses = np.array([msg_to_pose(p, f"{where}.poses[{k}]") for k, p in enumerate(msg.poses.poses)])
    if len(poses) < 2:
        raise RequestError(f"{where}.poses: a path needs at least 2 poses")
    if len(msg.phases) != len(poses):
        raise RequestError(f"{where}.phases: {len(msg.phases)} labels for {len(poses)} poses")
    return PartPath(
        part=msg.part,
        poses=poses,
        phases=tuple(msg.phases),
        length_m=msg.length_m,
        rotation_rad=msg.rotation_rad,
        straight_length_m=msg.straight_length_m,
        straight_rotation_rad=msg.straight_rotation_rad,
        planner=msg.planner,
        planning_time_s=msg.planning_time_s,
    )


def trajectory_to_msg(traj, stamp=None):
    """timing.JointTrajectory -> trajectory_msgs/JointTrajectory (positions, velocities,
    accelerations); a base/torso request (``joint_names``, ``times``, ``positions`` only: the base
    controller interpolates) -> one with positions only."""
    import rospy
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory(joint_names=list(traj.joint_names))
    if stamp is not None:
        msg.header.stamp = stamp
    rates = [getattr(traj, key, None) for key in ("velocities", "accelerations")]
    for k, t in enumerate(traj.times):
        velocities, accelerations = ([] if r is None else np.asarray(r[k], float).tolist() for r in rates)
        msg.points.append(
            JointTrajectoryPoint(
                positions=np.asarray(traj.positions[k], float).tolist(),
                velocities=velocities,
                accelerations=accelerations,
                time_from_start=rospy.Duration.from_sec(float(t)),
            )
        )
    return msg


def msg_to_trajectory(msg, field: str = "trajectory"):
    """trajectory_msgs/JointTrajectory -> timing.JointTrajectory (validated shapes, finite values)."""
    from pr2_assembly.arm_planning import JointTrajectory

    names, points = tuple(msg.joint_names), msg.points
    if not names or not points:
        raise RequestError(f"{field}: needs joint_names and at least one point")
    arrays = {}
    for key in ("positions", "velocities", "accelerations"):
        rows = [list(getattr(p, key)) or ([0.0] * len(names) if key != "positions" else []) for p in points]
        if any(len(r) != len(names) for r in rows):
            raise RequestError(f"{field}.points[].{key}: expected {len(names)} values per point")
        arrays[key] = np.array(rows, dtype=float)
        if not np.all(np.isfinite(arrays[key])):
            raise RequestError(f"{field}.points[].{key}: NaN or inf")
    times = np.array([p.time_from_start.to_sec() for p in points])
    return JointTrajectory(names, times, arrays["positions"], arrays["velocities"], arrays["accelerations"])


def motion_to_msg(motion):
    """arm_types.StepMotion -> pr2_assembly/StepMotion."""
    from trajectory_msgs.msg import JointTrajectory

    from pr2_assembly.msg import GripperCommand, MotionSegment, StepMotion

    segments = []
    for seg in motion.segments:
        traj = trajectory_to_msg(seg.trajectory) if seg.trajectory is not None else JointTrajectory()
        gripper = [
            GripperCommand(arm=g.side, position=g.position_m, max_effort=g.max_effort_n) for g in seg.gripper
        ]
        segments.append(MotionSegment(kind=seg.kind, arms=list(seg.arms), trajectory=traj, gripper=gripper))
    return StepMotion(
        part=motion.part,
        arms=list(motion.arms),
        grasps=list(motion.grasp_names),
        grasp_poses=[grasp_to_msg(motion.part, s, g) for s, g in zip(motion.arms, motion.grasps)],
        segments=segments,
    )


def msg_to_motion(msg):
    """pr2_assembly/StepMotion -> arm_types.StepMotion (segment durations from the trajectories)."""
    from pr2_assembly.arm_planning import (
        GRIPPER_ACTION_S,
        GripperCommand,
        MotionSegment,
        StepMotion,
    )

    segments = []
    for k, seg in enumerate(msg.segments):
        traj = (
            msg_to_trajectory(seg.trajectory, f"segments[{k}].trajectory") if seg.trajectory.points else None
        )
        gripper = tuple(GripperCommand(g.arm, g.position, g.max_effort) for g in seg.gripper)
        duration = traj.duration if traj is not None else GRIPPER_ACTION_S
        segments.append(MotionSegment(seg.kind, tuple(seg.arms), traj, gripper, duration))
    carry = next((s for s in segments if s.kind == "carry" and s.trajectory is not None), None)
    count = len(carry.trajectory.times) if carry else 0
    grasps = tuple(msg_to_grasp(g, f"grasp_poses[{k}]")[2] for k, g in enumerate(msg.grasp_poses))
    return StepMotion(msg.part, tuple(msg.arms), tuple(msg.grasps), tuple(segments), count, grasps=grasps)


def joints_to_msg(positions: dict):
    """dict joint -> rad (or m) -> pr2_assembly/JointPositions."""
    from pr2_assembly.msg import JointPositions

    return JointPositions(name=list(positions), position=[float(v) for v in positions.values()])


def msg_to_joints(msg, field: str) -> dict:
    """pr2_assembly/JointPositions -> dict joint -> value (mismatched lists or NaN raise RequestError)."""
    if len(msg.name) != len(msg.position):
        raise RequestError(f"{field}: {len(msg.name)} names for {len(msg.position)} positions")
    if len(set(msg.name)) != len(msg.name):
        raise RequestError(f"{field}.name: a joint is named twice")
    if not all(np.isfinite(msg.position)):
        raise RequestError(f"{field}.position: NaN or inf")
    return {n: float(v) for n, v in zip(msg.name, msg.position)}


def grasp_to_msg(part: str, side: str, grasp):
    """A part's Grasp held (or offered) on arm ``side`` -> pr2_assembly/HeldGrasp."""
    from pr2_assembly.msg import HeldGrasp

    return HeldGrasp(
        part=part,
        side=side,
        name=grasp.name,
        arm=grasp.arm,
        tool_in_part=pose_to_msg(grasp.tool_in_part),
        width=float(grasp.width),
    )


def msg_to_grasp(msg, field: str):
    """pr2_assembly/HeldGrasp -> (part, side, Grasp), validated (errors name ``field``)."""
    from pr2_assembly.model import Grasp
    from pr2_assembly.model.task import ARM_CHOICES, GRIPPER_MAX_OPENING_M

    if msg.side not in ("right", "left"):
        raise RequestError(f"{field}.side: expected 'right' or 'left', got {msg.side!r}")
    if msg.arm not in ARM_CHOICES:
        raise RequestError(f"{field}.arm: expected one of {list(ARM_CHOICES)}, got {msg.arm!r}")
    if not (np.isfinite(msg.width) and 0.0 <= msg.width <= GRIPPER_MAX_OPENING_M):
        raise RequestError(f"{field}.width: {msg.width} m outside [0, {GRIPPER_MAX_OPENING_M}]")
    tool = msg_to_pose(msg.tool_in_part, f"{field}.tool_in_part")
    return msg.part, msg.side, Grasp(msg.name, msg.arm, tool, float(msg.width))
