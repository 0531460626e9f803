"""Conversions between library types (4x4 numpy poses, dataclasses) and ROS messages, in one place."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion, Transform, TransformStamped, Vector3

from pr2_assembly.model import frames
from pr2_assembly.model.errors import RequestError
from pr2_assembly.model.geometry import is_finite_pose, pose_from_quat, quat_from_pose
from pr2_assembly.model.plan_types import PartPath, Step


def pose_to_msg(pose: np.ndarray) -> Pose:
    """4x4 pose -> geometry_msgs/Pose."""
    x, y, z = (float(v) for v in pose[:3, 3])
    qx, qy, qz, qw = (float(v) for v in quat_from_pose(pose))
    return Pose(position=Point(x, y, z), orientation=Quaternion(qx, qy, qz, qw))


def msg_to_pose(msg: Pose, field: str = "pose") -> np.ndarray:
    """geometry_msgs/Pose -> 4x4 pose; NaN or a zero quaternion raises RequestError naming ``field``."""
    quat = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
    position = np.array([msg.position.x, msg.position.y, msg.position.z])
    norm = np.linalg.norm(quat)
    if not np.all(np.isfinite(position)) or not np.isfinite(norm) or norm < 1e-6:
        raise RequestError(f"{field}: not a finite pose with a unit quaternion")
    pose = pose_from_quat(position, quat / norm)
    if not is_finite_pose(pose):
        raise RequestError(f"{field}: not a rigid transform")
    return pose


def vector_to_msg(vec) -> Vector3:
    """(3,) -> geometry_msgs/Vector3."""
    return Vector3(*(float(v) for v in vec))


def msg_to_vector(msg: Vector3, field: str) -> np.ndarray:
    """geometry_msgs/Vector3 -> unit (3,) vector; zero or NaN raises RequestError naming ``field``."""
    vec = np.array([msg.x, msg.y, msg.z], dtype=float)
    norm = np.linalg.norm(vec)
    if not np.isfinite(norm) or norm < 1e-9:
        raise RequestError(f"{field}: expected a non-zero finite direction")
    return vec / norm


def transform_stamped(pose: np.ndarray, parent: str, child: str, stamp) -> TransformStamped:
    """4x4 pose of ``child`` in ``parent`` -> geometry_msgs/TransformStamped."""
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    p = pose_to_msg(pose)
    msg.transform = Transform(
        translation=Vector3(p.position.x, p.position.y, p.position.z), rotation=p.orientation
    )
    return msg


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


def poses_to_pose_array(poses, stamp=None) -> PoseArray:
    """(N, 4, 4) -> geometry_msgs/PoseArray in the world frame."""
    msg = PoseArray(poses=[pose_to_msg(p) for p in poses])
    msg.header.frame_id = frames.WORLD
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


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


# ----------------------------------------------------------------------------- station view (issue 16)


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


def station_to_msg(seen, task):
    """pr2_assembly/StationView of ``seen`` (a station's view of ``task``, as
    ``pipeline.stations.station_task`` and ``base_planning.restrict_grasps`` make it): its robot
    setup, the parts whose start differs from ``task``'s and the parts whose grasps do."""
    from pr2_assembly.msg import StationView

    msg = StationView()
    if seen.robot is not None:
        msg.base_pose, msg.torso_height = [pose_to_msg(seen.robot.base_pose)], [seen.robot.torso_height]
    for part, own in zip(seen.parts, task.parts):
        if not np.array_equal(part.initial, own.initial):
            msg.parts.append(part.name)
            msg.part_poses.append(pose_to_msg(part.initial))
        if not _same_grasps(part.grasps, own.grasps):
            sides = [g.arm for g in part.grasps]
            if len(set(sides)) != len(sides) or not set(sides) <= {"right", "left"}:
                raise ValueError(f"{part.name}: a restricted part offers one grasp per arm, got {sides}")
            msg.only_grasps.extend(grasp_to_msg(part.name, g.arm, g) for g in part.grasps)
    return msg


def _same_grasps(a, b) -> bool:
    return len(a) == len(b) and all(
        g.name == h.name and g.arm == h.arm and np.array_equal(g.tool_in_part, h.tool_in_part)
        for g, h in zip(a, b)
    )


def msg_to_station(task, msg, field: str = "station"):
    """``task`` seen from the station of a pr2_assembly/StationView (empty fields keep the task's)."""
    import dataclasses

    if not (msg.base_pose or msg.torso_height or msg.parts or msg.only_grasps):
        return task
    robot = _station_robot(task, msg, field)
    poses = _station_poses(task, msg, field)
    parts = tuple(dataclasses.replace(p, initial=poses.get(p.name, p.initial)) for p in task.parts)
    seen = dataclasses.replace(task, robot=robot, parts=parts)
    for part, grasps in _station_grasps(task, msg, field).items():
        from pr2_assembly import base_planning

        seen = base_planning.restrict_grasps(seen, part, grasps)
    return seen


def _station_robot(task, msg, field: str):
    from pr2_assembly.model import RobotSetup
    from pr2_assembly.robot.base import check_torso

    if len(msg.base_pose) > 1 or len(msg.torso_height) > 1:
        raise RequestError(f"{field}: base_pose and torso_height take [] or one value")
    if task.robot is None:
        if msg.base_pose or msg.torso_height:
            raise RequestError(f"{field}: task {task.name} has no robot (robot: none), so no station")
        return None
    base = msg_to_pose(msg.base_pose[0], f"{field}.base_pose[0]") if msg.base_pose else task.robot.base_pose
    try:
        torso = check_torso(msg.torso_height[0]) if msg.torso_height else task.robot.torso_height
    except ValueError as exc:
        raise RequestError(f"{field}.torso_height[0]: {exc}") from None
    return RobotSetup(base_pose=base, torso_height=torso)


def _station_poses(task, msg, field: str) -> dict:
    names = {p.name for p in task.parts}
    if len(msg.parts) != len(msg.part_poses):
        raise RequestError(f"{field}.part_poses: {len(msg.part_poses)} poses for {len(msg.parts)} parts")
    poses = {}
    for k, (name, pose) in enumerate(zip(msg.parts, msg.part_poses)):
        if name not in names or name in poses:
            raise RequestError(f"{field}.parts[{k}]: {name!r} is not a part of {task.name} or is named twice")
        poses[name] = msg_to_pose(pose, f"{field}.part_poses[{k}]")
    return poses


def _station_grasps(task, msg, field: str) -> dict:
    """part -> {side: Grasp} of ``only_grasps`` (one per side and part)."""
    names, out = {p.name for p in task.parts}, {}
    for k, item in enumerate(msg.only_grasps):
        part, side, grasp = msg_to_grasp(item, f"{field}.only_grasps[{k}]")
        if part not in names:
            raise RequestError(f"{field}.only_grasps[{k}].part: {part!r} is not a part of {task.name}")
        if side in out.setdefault(part, {}):
            raise RequestError(f"{field}.only_grasps[{k}]: {part} has two grasps on the {side} arm")
        out[part][side] = grasp
    return out


def track_to_msg(track: np.ndarray, times: np.ndarray):
    """Base poses (M, 3) ``(x, y, yaw)`` measured at ``times`` (M,) s -> trajectory_msgs/JointTrajectory
    of the virtual joints odom_x, odom_y, odom_theta."""
    from types import SimpleNamespace

    from pr2_assembly.robot.base import BASE_JOINTS

    return trajectory_to_msg(SimpleNamespace(joint_names=BASE_JOINTS, times=times, positions=track))


def msg_to_track(msg) -> np.ndarray:
    """The base poses (M, 3) of a measured base trajectory (joints odom_x, odom_y, odom_theta)."""
    from pr2_assembly.robot.base import BASE_JOINTS

    if not msg.points:
        return np.zeros((0, 3))
    columns = [list(msg.joint_names).index(n) for n in BASE_JOINTS]
    return np.array([[p.positions[c] for c in columns] for p in msg.points], dtype=float)
