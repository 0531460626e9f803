"""The arm motion that pushes a released part home (a part with ``push`` in its task).

After the carry to the release pose, the release and the retreat, one arm closes its gripper
and moves in joint space to the pre-push pose (:data:`.push_motion.PRE_PUSH_M` behind the
fingertips' first pose), approaches in a Cartesian line, pushes along the part's insertion
direction to the goal (the part attached in the collision checker, as in a carry: it moves
with the fingertips), and backs off along the way it came. Every Cartesian segment is IK
followed with the arm planner's continuity and joint limits and checked as played. Segment
kinds: ``move``, ``approach``, ``push``, ``retreat``. Units m, rad, s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.arm_planning import arm_paths
from pr2_assembly.arm_planning.arm_types import Failure, GripperCommand, timed_segment
from pr2_assembly.arm_planning.arm_verify import carried_by_fk, check_segment
from pr2_assembly.arm_planning.push_motion import HOME_PUSHERS, PRE_PUSH_M, push_grasp, push_poses, tool_line
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.frames import ARMS
from pr2_assembly.robot.gripper import gripper_poses_in_torso, offset_along_approach
from pr2_assembly.robot.robot_model import home

PUSH_EFFORT_N = 10.0  # the closed gripper only has to stay closed
PUSH_GAP_CLOSED_M = 0.002  # not squeezed shut: fingers pressed on each other jar the solver
PUSH_SCALING = 0.2
"""Velocity and acceleration scaling of the push itself (at most): a part shoved fast tips over
on its rear edge instead of sliding."""


def push_segments(planner, part, joint_segment, set_static, pushers=HOME_PUSHERS) -> list | Failure:
    """Segments pushing ``part`` (at its release, ``part.push``) home with one closed gripper,
    the arm state updated; or the most advanced Failure of the arms and rolls tried;
    ``pushers``: the (roll, lift, pitch[, inset]) of :func:`.push_motion.push_grasp` tried (or
    grasp makers, :func:`_pusher_grasp`).

    ``joint_segment(planner, sides, goal, gaps, gripper)`` and ``set_static(planner, sides)``
    are the arm planner's own (a joint-space move, the idle arm as an obstacle)."""
    best = None
    for side in _sides(planner, part):
        for parked in _parkings(planner, side):
            for pusher in pushers:
                saved = {s: (planner.q[s].copy(), planner.gap[s]) for s in ARMS}
                grasp = _pusher_grasp(part, pusher)
                result = _parked(planner, parked, joint_segment)
                if not isinstance(result, Failure):
                    pushed = _one_push(planner, part, side, grasp, joint_segment, set_static)
                    result = pushed if isinstance(pushed, Failure) else [*result, *pushed]
                if not isinstance(result, Failure):
                    return result
                for s, (q, gap) in saved.items():
                    planner.q[s], planner.gap[s] = q, gap
                best = result if best is None or _rank(result) > _rank(best) else best
    planner.ctx.checker.set_part_pose(part.name, part.push.release(part.goal))
    return dataclasses.replace(best, reason=f"push home: {best.reason}")


def _pusher_grasp(part, pusher):
    """The fingertips' grasp of ``pusher``: (roll, lift, pitch[, inset]) of
    :func:`.push_motion.push_grasp`, or a callable ``(part, goal, direction) -> Grasp`` (the
    downward pushes of :mod:`.push_hook`)."""
    if callable(pusher):
        return pusher(part, part.goal, part.push.direction)
    return push_grasp(part, part.goal, part.push.direction, *pusher)


def _parkings(planner, side: str) -> list[tuple[str, ...]]:
    """The arms to move HOME before ``side`` pushes: none, then (if it is elsewhere) the other
    arm, which retreated beside the part it let go and may stand where the pusher passes."""
    other = next(s for s in ARMS if s != side)
    return [()] if np.max(np.abs(planner.q[other] - home(other))) < 1e-3 else [(), (other,)]


def _parked(planner, sides, joint_segment) -> list | Failure:
    """Joint-space moves of ``sides`` HOME (the arm state updated), or the Failure."""
    segments = []
    for side in sides:
        move = joint_segment(planner, (side,), {side: home(side)}, {side: planner.gap[side]})
        if isinstance(move, Failure):
            return dataclasses.replace(move, label=side)
        planner.q[side] = home(side)
        segments.append(move)
    return segments


def with_push(planner, part, path, motion, joint_segment, set_static):
    """``motion`` (a StepMotion carried to the release pose, ``path``'s end) and then the push
    home (:func:`push_segments`), or the push's Failure."""
    planner.ctx.checker.set_part_pose(part.name, path.poses[-1])
    segments = push_segments(planner, part, joint_segment, set_static)
    if isinstance(segments, Failure):
        return segments
    return dataclasses.replace(motion, segments=(*motion.segments, *segments))


def _rank(failure: Failure) -> tuple:
    return {"move": 0, "approach": 1, "push": 2, "retreat": 3}.get(failure.phase, 0), failure.waypoint


def _sides(planner, part) -> list[str]:
    """The arm on the side the part's rear face lies (its wrist trails outward) first."""
    y = (np.linalg.inv(planner.torso) @ part.goal[:, 3])[1]
    return list(ARMS) if y < 0 else list(reversed(ARMS))


def _one_push(planner, part, side: str, grasp, joint_segment, set_static) -> list | Failure:
    task, ctx, scaling = planner.task, planner.ctx, (planner.velocity_scaling, planner.acceleration_scaling)
    poses = push_poses(part.push, part.goal)
    tools = gripper_poses_in_torso(task, poses, grasp)
    pre = tool_line(offset_along_approach(tools[0], PRE_PUSH_M), tools[0])
    back = tool_line(tools[-1], offset_along_approach(tools[-1], PRE_PUSH_M))
    kin, gaps = ctx.kin[side], {side: 0.0}
    starts = arm_paths.first_solutions(kin, pre[0], [planner.q[side], home(side), kin.mid])
    if not starts:
        return Failure(ErrorCode.UNREACHABLE, f"{side} arm: no IK at the pre-push", "move", -1, side)
    set_static(planner, (side,))
    ctx.checker.set_part_pose(part.name, part.push.release(part.goal))
    found = arm_paths.follow_from_seeds(ctx, {side: pre}, {side: starts}, gaps, touching=part.name)
    if not found.success:
        return Failure(found.code, f"approach: {found.reason}", "approach", found.fail_index, side)
    carried = arm_paths.carried_along(part.name, poses, (side,))
    pushed = arm_paths.follow(ctx, {side: tools}, {side: found.q[side][-1]}, gaps, carried)
    if not pushed.success:
        return Failure(pushed.code, pushed.reason, "push", pushed.fail_index, side)
    ctx.checker.set_part_pose(part.name, part.goal)
    retreat = arm_paths.follow(ctx, {side: back}, {side: pushed.q[side][-1]}, gaps, touching=part.name)
    if not retreat.success:
        return Failure(retreat.code, f"retreat: {retreat.reason}", "retreat", retreat.fail_index, side)
    close = (GripperCommand(side, PUSH_GAP_CLOSED_M, PUSH_EFFORT_N),)
    ctx.checker.set_part_pose(part.name, part.push.release(part.goal))  # until the push, it lies there
    move = joint_segment(planner, (side,), {side: found.q[side][0]}, {side: planner.gap[side]}, close)
    if isinstance(move, Failure):
        return dataclasses.replace(move, label=side)
    segments = [move]
    touching = carried_by_fk(ctx, part.name, planner.torso, {side: grasp}, (side,))  # fingertips on it
    for kind, q in (("approach", found.q), ("push", pushed.q), ("retreat", retreat.q)):
        slow = tuple(min(v, PUSH_SCALING) for v in scaling) if kind == "push" else scaling
        if kind == "retreat":  # pushed home: the arm backs off the part at its goal
            ctx.checker.set_part_pose(part.name, part.goal)
        segment = timed_segment(kind, (side,), q[side], slow)
        failure = check_segment(ctx, segment, gaps, touching if kind == "push" else None, side)
        if failure is not None and kind != "push":  # the fingers beside the part: judged as carried
            failure = check_segment(ctx, segment, gaps, touching, side)
        if failure is not None:
            return failure
        segments.append(segment)
    planner.q[side], planner.gap[side] = retreat.q[side][-1].copy(), 0.0
    return segments
