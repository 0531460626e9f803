"""Two-arm re-grasp in a recovery: a fallen part one arm cannot hold, held with both arms.

The re-grasp rules of :mod:`.regrasp` and :mod:`.through_placement` hand the arm planner
grasps for one arm (and, for a part with listed pairs, a few pairs screened for nothing but
their span). A board that lies tilted or flat where it fell (kit_chair's seat, the chair's
seat) is picked only at an edge, and one gripper cannot hold it there ("one arm cannot hold"
every pick): its weight acts far from the fingers. The first plan carries such parts with two
arms (the arm planner pairs grasps, :func:`pr2_assembly.arm_planning.candidates`); this rule
does the same where the part lies: proposals on its mesh screened against the scene there (as
:func:`.regrasp.fallen_grasps` screens them), paired (right hand at the robot's lower y, tool points at
least :data:`.regrasp.PAIR_SPAN_M` apart, about the same approach), each pair kept only when
*both* arms have IK at every pose of the move and the two grippers hold the part
(:func:`pr2_assembly.arm_planning.grasp_load.pair_can_hold`). It is tried straight to the goal,
then through the set-downs of :func:`.regrasp.set_down_spots` (picked with a pair where it
lies, set down, carried on with a pair or the first plan's grasps). Only :mod:`.replanning`
uses it, after every one-arm re-grasp failed, so a plan without faults never gets here.
"""

from __future__ import annotations

import dataclasses

import fcl
import numpy as np

from pr2_assembly.arm_planning import pair_can_hold, scene_clearance
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.ordering import quantised
from pr2_assembly.pipeline import regrasp, through_placement
from pr2_assembly.robot.arm_collision import gripper_shapes_in_tool
from pr2_assembly.robot.gripper import gripper_poses_in_torso, open_width

MAX_PAIRS = 6  # two-arm pairs handed to the arm planner for one move, best first
POOL = 32  # of the screened proposals, the best this many (each side's IK checked) are paired
PAIR_PREFIX = "two_arm"
TURNS_TRIED = 16  # resting orientations searched for a two-arm set-down (each a spot search)


def hold_pairs(task, part: str, poses, seed: int, world=None) -> list[tuple]:
    """Up to :data:`MAX_PAIRS` (right grasp, left grasp) pairs on ``part`` of ``task`` for a
    move through ``poses`` (4, 4 each, world; the first is where it lies now): the task's
    grasps and proposals ranked from above at ``poses[0]``, their open grippers clear of
    ``world`` (default: :func:`.regrasp.scene_world`) at ``poses[0]`` (padded fingertips); the
    right grasp with right-arm IK at every pose, the left with left-arm IK; paired as
    :func:`.regrasp.fallen_pairs` pairs them (the right hand on the robot's right, in its base
    frame), widest first, the grippers holding the part."""
    moved = task.part(part)
    world = regrasp.scene_world(task, part) if world is None else world
    lying = np.asarray(poses[0], dtype=float)
    pool = [*moved.grasps, *regrasp.proposals_at(moved, lying, seed, world)]
    pool = [g for g in pool if not scene_clearance(world, part, g, [("where it lies", lying)], padded=True)]
    pool = pool[:POOL]
    reach = {side: [g for g in pool if arm_reaches(task, g, poses, side)] for side in ("right", "left")}
    orientations = np.array([np.asarray(p, dtype=float)[:3, :3] for p in poses])
    in_base = invert(np.asarray(task.robot.base_pose, dtype=float)) @ lying  # the part in the robot's frame
    found = []
    for right in reach["right"]:
        for left in reach["left"]:
            key = _pair_key(right, left, in_base)
            if key is not None:
                found.append((key, right, left))
    found.sort(key=lambda item: item[0])
    held = []
    for _key, right, left in found:
        if len(held) == MAX_PAIRS:
            break
        if pair_can_hold(moved, {"right": right, "left": left}, orientations) and grippers_apart(right, left):
            held.append((right, left))
    return held


def _pair_key(right, left, in_base: np.ndarray):
    """Sort key of a right/left pair on the part at ``in_base`` (4, 4: its pose in the robot's
    base frame) as the arm planner ranks its own pairs (about the same approach first, along one
    edge of a panel; then the widest), None if it is no pair: the right tool point at the lower
    y *of the robot* (a base turned or moved has its right elsewhere than at the world's lower
    y), at least :data:`.regrasp.PAIR_SPAN_M` apart."""
    if right is left:
        return None
    tr, tl = in_base @ right.tool_in_part, in_base @ left.tool_in_part
    span = quantised(np.linalg.norm(tr[:3, 3] - tl[:3, 3]))
    if quantised(tr[1, 3]) >= quantised(tl[1, 3]) or span < quantised(regrasp.PAIR_SPAN_M):
        return None
    return (bool(tr[:3, 0] @ tl[:3, 0] <= regrasp.PAIR_PARALLEL_COS), -span, right.name, left.name)


def grippers_apart(right, left) -> bool:
    """True when the two open (padded) grippers of ``right`` and ``left`` on one part do not
    touch each other (their tool poses in the part frame, so at any pose of the part)."""
    objects = []
    for grasp in (right, left):
        shapes = gripper_shapes_in_tool(open_width(grasp), padded=True)
        frames = [grasp.tool_in_part @ in_tool for _geometry, in_tool in shapes]
        objects.append(
            [fcl.CollisionObject(g, fcl.Transform(f[:3, :3], f[:3, 3])) for (g, _t), f in zip(shapes, frames)]
        )
    request = fcl.CollisionRequest()
    return not any(fcl.collide(a, b, request, fcl.CollisionResult()) for a in objects[0] for b in objects[1])


def arm_reaches(task, grasp, poses, side: str) -> bool:
    """True when the ``side`` arm has an IK solution for ``grasp`` at every part pose of
    ``poses`` (4, 4 each, world; collisions and the path between them not checked)."""
    arm = regrasp._arms()[side]
    targets = gripper_poses_in_torso(task, np.asarray(poses, dtype=float), grasp)
    return all(arm.ik(target, arm.mid).success for target in targets)


def with_pairs(task, part: str, pair_sets, keep_listed: bool = True):
    """``task`` with ``part``'s grasps those of the pairs of ``pair_sets`` (lists of (right,
    left) grasps, one list a move; renamed ``two_arm_<k>_r``/``_l``, each for its arm) after
    its listed ones (``keep_listed``), and its grasp pairs exactly those pairs: the arm planner
    tries its one-arm choices, then these pairs, and pairs nothing else."""
    moved = task.part(part)
    grasps, pairs, k = list(moved.grasps) if keep_listed else [], [], 0
    for pair_set in pair_sets:
        for right, left in pair_set:
            r = dataclasses.replace(right, name=f"{PAIR_PREFIX}_{k}_r", arm="right")
            lt = dataclasses.replace(left, name=f"{PAIR_PREFIX}_{k}_l", arm="left")
            grasps += [r, lt]
            pairs.append((r.name, lt.name))
            k += 1
    grown = dataclasses.replace(moved, grasps=tuple(grasps), grasp_pairs=tuple(pairs))
    return dataclasses.replace(task, parts=tuple(grown if p is moved else p for p in task.parts))


def tries(current, first_steps, part: str, poses: tuple, seed: int):
    """The two-arm re-grasps of ``part``, yielded in the order tried, as (where, set-down pose
    or None, depart, task with the pairs): straight from where it lies to its goal, then
    through each set-down of :func:`.regrasp.set_down_spots`, then through up to
    :data:`.through_placement.MAX_PLACEMENTS` set-downs on a resting face
    (:func:`through_set_downs`); a pair picks it where it lies and sets it down, the move on
    keeps the part's listed grasps and gets pairs from the set-down to the goal. A try without
    a pair for its pick is left out. ``poses``: (where it lies, where it started, its goal),
    4x4 each. Lazy: each try's pairs are found only when the one before it failed."""
    moved = current.part(part)
    lying, initial, goal = (np.asarray(p, dtype=float) for p in poses)
    direct = hold_pairs(current, part, (lying, goal), seed)
    if direct:
        yield "straight to its goal", None, None, with_pairs(current, part, [direct])
    spots = regrasp.set_down_spots(first_steps, moved, lying, initial, goal)
    for where, spot, depart in [*spots, *through_set_downs(current, part, lying)]:
        picks = hold_pairs(current, part, (lying, spot), seed)
        if picks:
            on = hold_pairs(current, part, (spot, goal), seed)
            yield where, spot, depart, with_pairs(current, part, [picks, on])


def through_set_downs(current, part: str, lying: np.ndarray):
    """(where, pose, depart) of up to :data:`.through_placement.MAX_PLACEMENTS` free spots on
    the surface ``part`` lies on, one a resting orientation of the first :data:`TURNS_TRIED`
    (:func:`.through_placement.resting_orientations`, the goal's own first), lazily."""
    goal = np.asarray(current.part(part).goal, dtype=float)
    turns = through_placement.resting_orientations(current.part(part).mesh, goal)[:TURNS_TRIED]
    found = 0
    for turn in turns:
        spot = through_placement.free_spot(current, part, turn, lying)
        if spot is None:
            continue
        found += 1
        yield f"set down at {np.round(spot[:3, 3], 3).tolist()} m on a resting face", spot, regrasp.UP.copy()
        if found == through_placement.MAX_PLACEMENTS:
            return
