"""Steps that end or start with the part in hand (pick, drive, place: the base drives between).

A *pick half* is planned as any step but stops after the carry: the gripper stays closed and the
arm holds still while the base drives. The *place half* starts with the part already in the
gripper where the pick half left it (the base moved, the arm did not): no joint-space move, no
approach, no closing; the carry follows the part path from the holding configuration exactly,
then the gripper opens and the arm retreats. Units: m, rad, s.
"""

from __future__ import annotations

import time

import numpy as np

from pr2_assembly.arm_planning import arm_paths
from pr2_assembly.arm_planning.arm_paths import densify_path
from pr2_assembly.arm_planning.arm_types import Failure, StepMotion, gripper_segment
from pr2_assembly.arm_planning.arm_verify import checked_motion, holdable_carry
from pr2_assembly.arm_planning.grasp_choice import Candidate
from pr2_assembly.arm_planning.grasps import release_commands
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.frames import ARMS
from pr2_assembly.robot.gripper import gripper_poses_in_torso

HELD_TOLERANCE_M = 1e-3
"""The holding tool frame must sit this close to where the place half's path starts (m)."""


def set_static(planner, moving) -> None:
    """The arms that do not move in a segment, at their current configuration, as obstacles."""
    planner.ctx.checker.static.clear()
    for side in ARMS:
        if side not in moving:
            planner.ctx.checker.set_static_arm(side, planner.q[side], planner.gap[side])


def stack(q: dict, sides) -> np.ndarray:
    return np.hstack([q[s] for s in sides])


def retreat(planner, part, dense, source, cand: Candidate, carry_q: dict):
    """``(q, gaps)``: retreat joint paths per side with the part left at its target and the
    finger openings they let go by (:func:`arm_paths.release_escape`), or a Failure."""
    planner.ctx.checker.set_part_pose(part.name, dense[-1])
    last = {s: gripper_poses_in_torso(planner.task, dense[-1], cand.grasps[s]) for s in cand.sides}
    start = {s: carry_q[s][-1] for s in cand.sides}
    grasps = {s: cand.grasps[s] for s in cand.sides}
    found, gaps = arm_paths.release_escape(planner.ctx, last, start, grasps, planner.torso)
    if found.success:
        return found.q, gaps
    planner.ctx.checker.set_part_pose(part.name, dense[0])
    return Failure(found.code, f"retreat: {found.reason}", "retreat", int(source[-1]), cand.label)


def _off_hand(planner, targets: dict, sides) -> str:
    """Why the holding arms do not hold the path's first pose ("" when they do)."""
    for side in sides:
        tool = planner.ctx.kin[side].fk(planner.q[side])
        gap = float(np.linalg.norm(tool[:3, 3] - targets[side][0][:3, 3]))
        if gap > HELD_TOLERANCE_M:
            return f"the {side} hand is {gap * 1000:.1f} mm from where the held part's path starts"
    return ""


def held_step(planner, step, path, grasps: dict) -> StepMotion | Failure:
    """The place half of a step whose part is in hand (side -> Grasp): carry, release, retreat."""
    started = time.monotonic()
    part, cand = planner.task.part(step.part), Candidate(dict(grasps))
    sides, scaling = cand.sides, (planner.velocity_scaling, planner.acceleration_scaling)
    dense, source = densify_path(path.poses)
    planner.ctx.checker.set_part_pose(part.name, dense[0])
    targets = {s: gripper_poses_in_torso(planner.task, dense, cand.grasps[s]) for s in sides}
    off = _off_hand(planner, targets, sides)
    if off:
        return Failure(ErrorCode.INVALID_POSE, off, "carry", 0, cand.label)
    set_static(planner, sides)
    widths = {s: cand.grasps[s].width for s in sides}
    carried = arm_paths.carried_along(part.name, dense, sides)
    carry = arm_paths.follow(planner.ctx, targets, {s: planner.q[s] for s in sides}, widths, carried)
    if not carry.success:
        return Failure(carry.code, carry.reason, "carry", int(source[carry.fail_index]), cand.label)
    segment = holdable_carry(planner.ctx, planner.torso, part, cand, stack(carry.q, sides), scaling)
    if isinstance(segment, Failure):
        return segment
    found = retreat(planner, part, dense, source, cand, carry.q)
    if isinstance(found, Failure):
        return found
    retreat_q, gaps = found
    opened = release_commands(cand.grasps, gaps)
    back = checked_motion(planner.ctx, "retreat", sides, stack(retreat_q, sides), scaling, gaps)
    if isinstance(back, Failure):
        return back
    for s in sides:
        planner.q[s], planner.gap[s] = retreat_q[s][-1].copy(), gaps[s]
    segments = (segment, gripper_segment("release", opened), back)
    names = tuple(cand.grasps[s].name for s in sides)
    chosen = tuple(cand.grasps[s] for s in sides)
    return StepMotion(part.name, sides, names, segments, len(dense), time.monotonic() - started, chosen)
