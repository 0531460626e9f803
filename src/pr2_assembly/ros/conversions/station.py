"""The task seen from a base station (issue 16) <-> pr2_assembly/StationView."""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.errors import RequestError
from pr2_assembly.ros.conversions.geometry import msg_to_pose, pose_to_msg
from pr2_assembly.ros.conversions.plans import grasp_to_msg, msg_to_grasp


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
