"""The arm motion of a step whose part is held by a two-handed squeeze (``part.squeezes``).

Both grippers close first (they open nothing: the fingertips' front is the pad), move in joint
space to :data:`SQUEEZE_PRE_M` plus the press depth out from their faces, approach together
along the faces' normals to the pressed pose (the fingertips ``depth_m`` inside the face, the
part resting where it lies: the fingers may touch it), press (a ``grasp`` segment whose gripper
commands carry the squeeze force, :func:`press_commands`), carry with both arms in one
trajectory (the two-arm carry's IK following; the part attached to both holders in the
collision checker), stop pressing (a ``release`` segment) and back off along the normals the
same distance. Which hand presses which face is the task's (``right``/``left`` pads). Units
m, rad, s, N.

The simulator's side of the gripper commands: a closed gripper commanded closed again with an
effort while its fingertips touch a part presses it (:mod:`pr2_assembly.simulation.sim_squeeze`);
an effort of 0 or an opening stops the press.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from pr2_assembly.arm_planning import arm_paths
from pr2_assembly.arm_planning.arm_paths import densify_path
from pr2_assembly.arm_planning.arm_types import (
    Failure,
    GripperCommand,
    StepMotion,
    gripper_segment,
    timed_segment,
)
from pr2_assembly.arm_planning.arm_verify import carried_by_fk, check_segment
from pr2_assembly.arm_planning.held_carry import set_static, stack
from pr2_assembly.arm_planning.push_motion import tool_line
from pr2_assembly.arm_planning.squeeze import SqueezeCarry, squeeze_force_n, squeeze_grasps
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.solids import solid_centre_of_mass
from pr2_assembly.robot.gripper import gripper_poses_in_torso, offset_along_approach
from pr2_assembly.robot.robot_model import home

SQUEEZE_PRE_M = 0.03
"""The approach starts this far out from the face (a closed gripper opens nothing; make_task's
reach model uses the same, ``authoring.grasp_reach.SQUEEZE_PRE_GRASP_M``)."""
PAD_MU = 0.7
"""Friction of the fingertips' front on a printed part: the simulator's contact ``mu``."""
CLOSE_EFFORT_N = 10.0
"""Closing the empty grippers before the approach: they only have to shut."""
SQUEEZE_SCALING = 0.5
"""Velocity and acceleration scaling of a squeezed carry (at most): the force carries twice the
weight (:data:`.squeeze.SAFETY`), the rest is for the carry's accelerations (0.33 mm drift
measured at half the joint limits)."""
GAPS = {side: 0.0 for side in ARMS}


def press_commands(part, effort: float | None = None) -> tuple[GripperCommand, ...]:
    """Both closed grippers pressing with the force friction needs for ``part``'s weight (or
    ``effort`` N; 0 stops the press)."""
    force = squeeze_force_n(part.mass, PAD_MU) if effort is None else effort
    return tuple(GripperCommand(side, 0.0, force) for side in ARMS)


def held_squeeze(part, grasps: dict):
    """The squeeze of ``part`` (:class:`~pr2_assembly.model.squeeze_hold.SqueezeHold`) whose
    pressed grasps side -> grasp are, or None (a pinch)."""
    names = {s: g.name for s, g in grasps.items()}
    return next(
        (h for h in part.squeezes if {s: g.name for s, g in squeeze_grasps(h).items()} == names), None
    )


def hold_carry(part, hold) -> SqueezeCarry:
    """The per-pose verdict (:class:`.squeeze.SqueezeCarry`) of a task's squeeze ``hold`` of
    ``part``: the right pad's normal is the axis; its offset from the centre of mass is the
    right pad's point's, across the axis (both pads lie on one line along it)."""
    axis = np.asarray(hold.right.normal, dtype=float)
    arm = np.asarray(hold.right.point, dtype=float) - solid_centre_of_mass(part.mesh)
    return SqueezeCarry.of(axis, arm - (arm @ axis) * axis, part.mass, PAD_MU)


def slip_failure(part, hold, dense, source, label: str) -> Failure | None:
    """A ``carry`` Failure at the first pose of the dense part path (N, 4, 4) where the squeeze
    does not hold the part (:func:`.squeeze.squeeze_carries`), else None: make_task checks it
    at the pick and goal, the object planner along its paths; this guards other paths."""
    slip = hold_carry(part, hold).first_slip(dense)
    if slip is None:
        return None
    reason = f"the squeeze does not hold {part.name} at path pose {int(source[slip])} (tilted)"
    return Failure(ErrorCode.SLIPPED, reason, "carry", int(source[slip]), label)


def squeezed(part, grasps: dict) -> bool:
    """True when side -> grasp is one of ``part``'s squeezes (a held part in a place half)."""
    return held_squeeze(part, grasps) is not None


def squeeze_escape(ctx, part, tools: dict, start: dict, grasps: dict):
    """The closed grippers of ``part``'s squeeze ``grasps`` backing off their faces from the
    pressed ``tools`` (side -> (4, 4), torso frame; the arms at ``start``), the part resting
    in the checker: an :class:`.arm_paths.Follow` (the object and base planners' approach and
    retreat check of a squeeze, as the pinch's :func:`.arm_paths.escape`)."""
    return _back_off(ctx, tools, start, SQUEEZE_PRE_M + held_squeeze(part, grasps).depth_m, part.name)


def squeeze_step(planner, part, path, joint_segment, hold: bool = False) -> StepMotion | Failure:
    """The step's motion with the first of ``part``'s squeezes that works (the planner's arm
    state updated), or the most advanced Failure; ``hold``: stop after the carry, pressing
    (pick, drive, place). ``joint_segment`` is the arm planner's joint-space move."""
    started = time.monotonic()
    dense, source = densify_path(path.poses)
    failures = []
    for squeeze in part.squeezes:
        saved = ({s: q.copy() for s, q in planner.q.items()}, dict(planner.gap))
        result = _one_squeeze(planner, part, dense, source, squeeze, joint_segment, hold)
        if not isinstance(result, Failure):
            return _motion(part, squeeze_grasps(squeeze), result, len(dense), started)
        planner.q, planner.gap = saved
        failures.append(result)
    planner.ctx.checker.set_part_pose(part.name, dense[0])
    rank = {"move": 0, "approach": 1, "carry": 2, "retreat": 3}
    best = max(failures, key=lambda f: (rank.get(f.phase, 0), f.waypoint))
    reason = f"{len(failures)} squeeze(s) failed; best {best.label} failed in {best.phase}: {best.reason}"
    return dataclasses.replace(best, reason=reason)


def held_squeeze_step(planner, step, path, grasps: dict) -> StepMotion | Failure:
    """The place half of a squeezed part (side -> pressed grasp, the arms at the planner's
    state pressing it where the pick half left it): carry in step, stop pressing, back off."""
    started = time.monotonic()
    part = planner.task.part(step.part)
    squeeze = held_squeeze(part, grasps)
    label = f"squeeze {squeeze.name}"
    dense, source = densify_path(path.poses)
    slipped = slip_failure(part, squeeze, dense, source, label)
    if slipped is not None:
        return slipped
    planner.ctx.checker.set_part_pose(part.name, dense[0])
    set_static(planner, ARMS)
    targets = {s: gripper_poses_in_torso(planner.task, dense, grasps[s]) for s in ARMS}
    carried = arm_paths.carried_along(part.name, dense, ARMS)
    carry = arm_paths.follow(planner.ctx, targets, {s: planner.q[s] for s in ARMS}, GAPS, carried)
    if not carry.success:
        return Failure(carry.code, carry.reason, "carry", int(source[carry.fail_index]), label)
    segment = _carry_segment(planner, part, grasps, carry.q, label)
    if isinstance(segment, Failure):
        return segment
    _arms_at(planner, {s: carry.q[s][-1] for s in ARMS})
    released = release_segments(planner, part, squeeze, dense[-1], {s: targets[s][-1] for s in ARMS}, label)
    if isinstance(released, Failure):
        return released
    return _motion(part, grasps, [segment, *released], len(dense), started)


def _one_squeeze(planner, part, dense, source, squeeze, joint_segment, hold: bool) -> list | Failure:
    ctx, grasps = planner.ctx, squeeze_grasps(squeeze)
    label = f"squeeze {squeeze.name}"
    slipped = slip_failure(part, squeeze, dense, source, label)
    if slipped is not None:
        return slipped
    set_static(planner, ARMS)
    ctx.checker.set_part_pose(part.name, dense[0])
    targets = {s: gripper_poses_in_torso(planner.task, dense, grasps[s]) for s in ARMS}
    seeds = {s: arm_paths.first_solutions(ctx.kin[s], targets[s][0], [planner.q[s], home(s)]) for s in ARMS}
    carried = arm_paths.carried_along(part.name, dense, ARMS)
    carry = arm_paths.follow_from_seeds(ctx, targets, seeds, GAPS, carried)
    if not carry.success:
        return Failure(carry.code, carry.reason, "carry", int(source[carry.fail_index]), label)
    out = SQUEEZE_PRE_M + squeeze.depth_m
    first = {s: targets[s][0] for s in ARMS}
    approach = _off_faces(ctx, first, {s: carry.q[s][0] for s in ARMS}, out, part.name)
    if isinstance(approach, str):
        return Failure(ErrorCode.ARM_COLLISION, f"approach: {approach}", "approach", 0, label)
    approach = {s: approach[s][::-1] for s in ARMS}
    segments = _timed(planner, part, grasps, approach, carry.q, label)
    if isinstance(segments, Failure):
        return segments
    close = tuple(GripperCommand(s, 0.0, CLOSE_EFFORT_N) for s in ARMS)
    move = joint_segment(planner, ARMS, {s: approach[s][0] for s in ARMS}, GAPS, close)
    if isinstance(move, Failure):
        return dataclasses.replace(move, label=label)
    pressing = [move, segments[0], gripper_segment("grasp", press_commands(part)), segments[1]]
    _arms_at(planner, {s: carry.q[s][-1] for s in ARMS})
    if hold:
        return pressing
    released = release_segments(planner, part, squeeze, dense[-1], {s: targets[s][-1] for s in ARMS}, label)
    return released if isinstance(released, Failure) else [*pressing, *released]


def release_segments(planner, part, squeeze, pose, tools: dict, label: str) -> list | Failure:
    """Stop pressing and back off along the normals (the planner's arm state updated), the part
    left at ``pose`` (4x4, world); ``tools``: side -> pressed tool pose where the carry ends
    (torso frame), the arms at the planner's state."""
    ctx, scaling = planner.ctx, (planner.velocity_scaling, planner.acceleration_scaling)
    ctx.checker.set_part_pose(part.name, pose)
    start = {s: planner.q[s] for s in ARMS}
    back = _off_faces(ctx, tools, start, SQUEEZE_PRE_M + squeeze.depth_m, part.name)
    if isinstance(back, str):
        return Failure(ErrorCode.ARM_COLLISION, f"retreat: {back}", "retreat", -1, label)
    retreat = timed_segment("retreat", ARMS, stack(back, ARMS), scaling)
    failure = check_segment(ctx, retreat, GAPS, label=label, touching=part.name)
    if failure is not None:
        return failure
    _arms_at(planner, {s: back[s][-1] for s in ARMS})
    return [gripper_segment("release", press_commands(part, 0.0)), retreat]


def _off_faces(ctx, tools: dict, start: dict, distance: float, touching: str) -> dict | str:
    """Joint paths per side of :func:`_back_off`, or why not."""
    found = _back_off(ctx, tools, start, distance, touching)
    return found.q if found.success else found.reason


def _back_off(ctx, tools: dict, start: dict, distance: float, touching: str):
    """The Follow of the arms from the pressed tools (side -> (4, 4), torso frame) out
    ``distance`` (m) along their -x, 1 cm steps, the fingers allowed on the resting part
    ``touching``."""
    lines = {s: tool_line(tools[s], offset_along_approach(tools[s], distance)) for s in tools}
    return arm_paths.follow(ctx, lines, start, GAPS, touching=touching)


def _timed(planner, part, grasps: dict, approach: dict, carry_q: dict, label: str) -> list | Failure:
    """The approach (fingers on the resting part) and the carry (the part on both pads, slowed to
    :data:`SQUEEZE_SCALING`), timed and checked as played."""
    ctx, scaling = planner.ctx, (planner.velocity_scaling, planner.acceleration_scaling)
    approach_seg = timed_segment("approach", ARMS, stack(approach, ARMS), scaling)
    failure = check_segment(ctx, approach_seg, GAPS, label=label, touching=part.name)
    if failure is not None:
        return failure
    carry = _carry_segment(planner, part, grasps, carry_q, label)
    return carry if isinstance(carry, Failure) else [approach_seg, carry]


def _carry_segment(planner, part, grasps: dict, carry_q: dict, label: str):
    """The carry on both pads, slowed to :data:`SQUEEZE_SCALING`, checked as played (the part
    where the right pad has it); or a Failure."""
    scaling = (planner.velocity_scaling, planner.acceleration_scaling)
    carry = timed_segment(
        "carry", ARMS, stack(carry_q, ARMS), tuple(min(v, SQUEEZE_SCALING) for v in scaling)
    )
    holding = carried_by_fk(planner.ctx, part.name, planner.torso, grasps, ARMS)
    failure = check_segment(planner.ctx, carry, GAPS, holding, label)
    return carry if failure is None else failure


def _arms_at(planner, q: dict) -> None:
    for side in ARMS:
        planner.q[side], planner.gap[side] = q[side].copy(), 0.0


def _motion(part, grasps: dict, segments: list, waypoints: int, started: float) -> StepMotion:
    chosen = tuple(grasps[s] for s in ARMS)
    names = tuple(g.name for g in chosen)
    return StepMotion(part.name, ARMS, names, tuple(segments), waypoints, time.monotonic() - started, chosen)
