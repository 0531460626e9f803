"""The carry and approach of one grasp/arm candidate: nearest IK first, else the free joint
resolved along the path (:mod:`.redundancy`).

The carry follows the nearest IK solutions from the arm planner's first solutions; where that
fails (a branch jump, a joint limit, a collision at a waypoint, or a start without an
approach), a one-arm carry is resolved along the whole path with its chords checked, from the
starts whose approach the arm follows. The arm planner asks for it only when no candidate works
by the nearest IK (so every plan that did is the same), and also when the nearest-IK carry it
found hits something between its waypoints as the controller plays it.
``planner`` is the arm planner's per-call state (task, ctx, torso, q, deadline). Units m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

from pr2_assembly.arm_planning import arm_paths, redundancy
from pr2_assembly.arm_planning.arm_paths import Follow
from pr2_assembly.arm_planning.arm_types import Failure
from pr2_assembly.arm_planning.grasp_choice import Candidate
from pr2_assembly.robot.gripper import gripper_poses_in_torso, open_width
from pr2_assembly.robot.robot_model import home


@dataclass(frozen=True, eq=False)
class CarryFound:
    """Joint paths per side: the carry (from the grasp) and the approach (ending at the grasp);
    ``resolved``: the carry is the resolved one."""

    carry: dict
    approach: dict
    resolved: bool = False


def _nearest_carry(planner, part, dense, cand: Candidate) -> Follow:
    task, sides = planner.task, cand.sides
    targets = {s: gripper_poses_in_torso(task, dense, cand.grasps[s]) for s in sides}
    kin = planner.ctx.kin
    seeds = {
        s: arm_paths.first_solutions(kin[s], targets[s][0], [planner.q[s], home(s), kin[s].mid])
        for s in sides
    }
    gaps = {s: cand.grasps[s].width for s in sides}
    carried = arm_paths.carried_along(part.name, dense, sides)
    return arm_paths.follow_from_seeds(planner.ctx, targets, seeds, gaps, carried)


def carry_and_approach(
    planner, part, dense, source, cand: Candidate, hold: bool = False, resolve=True, nearest=None
):
    """The candidate's :class:`CarryFound`, or a Failure (the nearest-IK one when it got further).

    ``dense`` (N, 4, 4) part poses, ``source`` (N,) their path waypoints; ``hold``: the part
    stays in hand after the carry (any end will do, no retreat); ``resolve``: a one-arm carry
    the nearest IK does not carry is resolved; ``nearest``: the Failure this call returned for
    the candidate from the same arm state before (its nearest IK is not followed again)."""
    first = (
        nearest if nearest is not None else _nearest_carry_and_approach(planner, part, dense, source, cand)
    )
    if isinstance(first, CarryFound) or len(cand.sides) > 1 or not resolve:
        return first
    resolved = resolved_and_approach(planner, part, dense, source, cand, hold)
    if isinstance(resolved, Failure) and first.phase == "carry" and first.waypoint >= resolved.waypoint:
        return first
    return resolved


def _nearest_carry_and_approach(planner, part, dense, source, cand: Candidate):
    """The :class:`CarryFound` by the nearest IK, or the Failure of its carry or approach."""
    carry = _nearest_carry(planner, part, dense, cand)
    if not carry.success:
        return Failure(carry.code, carry.reason, "carry", int(source[carry.fail_index]), cand.label)
    approach = _approach(planner, dense, cand, {s: carry.q[s][0] for s in cand.sides})
    if not approach.success:
        return Failure(approach.code, f"approach: {approach.reason}", "approach", 0, cand.label)
    return CarryFound(carry.q, {s: approach.q[s][::-1] for s in cand.sides})


def resolved_and_approach(planner, part, dense, source, cand: Candidate, hold: bool = False):
    """The one-arm candidate's resolved :class:`CarryFound` (:func:`redundancy.resolved_carry`,
    by the planner's call deadline), or a Failure naming where no branch went on or why the
    approach to its start fails."""
    (side,) = cand.sides
    grasp = cand.grasps[side]
    resolved = redundancy.resolved_carry(planner, part.name, dense, side, grasp, hold, planner.deadline)
    if not resolved.success:
        waypoint = int(source[resolved.fail_index])
        return Failure(resolved.code, resolved.reason, "carry", waypoint, cand.label)
    approach = _approach(planner, dense, cand, {side: resolved.q[side][0]})
    if not approach.success:
        return Failure(approach.code, f"approach: {approach.reason}", "approach", 0, cand.label)
    return CarryFound(resolved.q, {side: approach.q[side][::-1]}, True)


def _approach(planner, dense, cand: Candidate, start: dict) -> Follow:
    """The Cartesian approach (as backed out of the grasp, open) from ``start`` (side -> (7,))."""
    first = {s: gripper_poses_in_torso(planner.task, dense[0], cand.grasps[s]) for s in cand.sides}
    gaps = {s: open_width(cand.grasps[s]) for s in cand.sides}
    return arm_paths.escape(planner.ctx, first, start, gaps, planner.torso)
