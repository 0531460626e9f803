"""Joint paths of the arms along tool-frame paths: IK with nearest-branch continuity.

Along a tool path every IK is seeded with the previous solution and keeps the nearest branch
(continuous joints unwrapped toward the seed, so nothing jumps by 2 pi). A waypoint whose
nearest solution moves a joint by more than ``max_step`` is approached in 1 mm / 0.2 deg parts
(a near-singular wrist turns fast but continuously); if a part still needs such a step, the
waypoint counts as unreachable, since that is a branch jump. Each waypoint is collision-checked
with the carried part attached. Joint-space moves between such paths are in
:mod:`.joint_moves`. Joint arrays are (N, 7) per arm, in chain order; units rad, m, s.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pr2_assembly.arm_planning.arm_types import (
    CARTESIAN_STEP_M,
    CARTESIAN_STEP_RAD,
    PRE_GRASP_DISTANCE_M,
)
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.model.geometry import interpolate, interpolation_steps
from pr2_assembly.robot.arm_collision import ArmCollisionChecker, CarriedPart
from pr2_assembly.robot.gripper import gripper_poses_in_torso, offset_along_approach, release_widths
from pr2_assembly.robot.kinematics import REFINE_PARTS, ArmKinematics, ik_refined

_LOG = logging.getLogger(__name__)

FIRST_SOLUTION_SPREAD_RAD = 0.5


@dataclass(frozen=True, eq=False)
class Follow:
    """Outcome of following a tool path: joint paths per side, or the first failing waypoint.

    ``q`` maps side -> (M, 7) with M >= the number of waypoints: a refined step adds its parts,
    so rows are not indexed by waypoint (the first and last are the path's ends).
    ``fail_index`` is a waypoint index.
    """

    success: bool
    q: dict
    fail_index: int = -1
    reason: str = ""
    code: ErrorCode = ErrorCode.SUCCESS


@dataclass(eq=False)
class ArmContext:
    """What the per-step search shares: kinematics, collision checker and limits."""

    kin: dict
    checker: ArmCollisionChecker
    max_step: float
    seed: int = 0
    time_budget_s: float = 5.0


def densify_path(poses) -> tuple[np.ndarray, np.ndarray]:
    """Part poses at most 1 cm / 2 deg apart, and for each the index of the path waypoint.

    Returns
    -------
    dense : (M, 4, 4) ndarray
    source : (M,) int ndarray
        Smallest original index at or after each dense pose (the waypoint a failure names).
    """
    poses = np.asarray(poses, dtype=float)
    dense, source = [poses[0]], [0]
    for j in range(1, len(poses)):
        n = interpolation_steps(poses[j - 1], poses[j], CARTESIAN_STEP_M, CARTESIAN_STEP_RAD)
        dense.extend(interpolate(poses[j - 1], poses[j], np.arange(1, n + 1) / n))
        source.extend([j] * n)
    return np.array(dense), np.array(source)


def first_solutions(kin: ArmKinematics, target: np.ndarray, preferred, count: int = 4) -> list[np.ndarray]:
    """Distinct IK solutions for the first waypoint, nearest the preferred seeds first.

    Parameters
    ----------
    target : (4, 4) ndarray
        Tool pose in torso_lift_link.
    preferred : sequence of (7,) ndarray
        Seeds in order of preference (current configuration, HOME, mid-range).
    count : int
        Most solutions returned; extra ones come from other IK branches (shoulder-pan grid).
    """
    found = []
    for seed in preferred:
        result = kin.ik(target, seed)
        if result.success:
            _add_distinct(found, result.q)
    reference = preferred[0]
    others = sorted(kin.ik_all(target, reference, pan_step=0.1), key=lambda q: np.max(np.abs(q - reference)))
    for q in others:
        if len(found) >= count:
            break
        _add_distinct(found, q)
    return found[:count]


def _add_distinct(found: list, q: np.ndarray) -> None:
    if all(np.max(np.abs(q - other)) > FIRST_SOLUTION_SPREAD_RAD for other in found):
        found.append(np.asarray(q, dtype=float))


def follow(ctx: ArmContext, targets: dict, start: dict, gaps: dict, carried=None, touching=None) -> Follow:
    """IK along tool paths of one or two arms from known first solutions.

    Parameters
    ----------
    targets : dict of str -> (N, 4, 4) ndarray
        Side -> tool poses in torso_lift_link (same N for both sides).
    start : dict of str -> (7,) ndarray
        Side -> solution at waypoint 0.
    gaps : dict of str -> float
        Finger openings (m) along the path.
    carried : callable, optional
        ``k -> CarriedPart`` (the held part at waypoint k) or None.
    touching : str, optional
        Resting part the fingers may touch.

    Collisions are checked at the waypoints; between them (and at a refined step's parts) the
    caller checks the timed motion as played (:mod:`pr2_assembly.arm_planning.arm_verify`).
    """
    sides = list(targets)
    paths = {side: [np.asarray(start[side], dtype=float)] for side in sides}
    for k in range(len(targets[sides[0]])):
        if k > 0:
            steps = _ik_step(ctx, targets, k, {side: paths[side][-1] for side in sides})
            if isinstance(steps, str):
                return Follow(False, {}, k, steps, ErrorCode.UNREACHABLE)
            for side in sides:
                paths[side].extend(steps[side])
        moving = {side: (paths[side][-1], gaps[side]) for side in sides}
        hit = ctx.checker.check(moving, carried(k) if carried else None, touching)
        if hit:
            return Follow(False, {}, k, hit, ErrorCode.ARM_COLLISION)
    return Follow(True, {side: np.array(paths[side]) for side in sides})


def _ik_step(ctx: ArmContext, targets: dict, k: int, current: dict) -> dict | str:
    """Side -> configurations from waypoint ``k - 1`` to ``k``: one, or refined ones for every arm.

    A step too large for one arm is refined (:func:`kinematics.ik_refined`) for all of them,
    so two arms keep the same waypoints; the carry between waypoints is checked as played.
    Returns the reason instead when no continuous solution exists.
    """
    direct, why = {}, ""
    for side, goals in targets.items():
        result = ctx.kin[side].ik(goals[k], current[side], max_joint_step=ctx.max_step)
        if result.success:
            direct[side] = [result.q]
        elif result.error_code == ErrorCode.LIMIT_VIOLATION:  # a step too large: refine it
            why = why or result.message
        else:  # no solution at the waypoint at all
            return result.message
    if not why:
        return direct
    refined = {}
    for side, goals in targets.items():
        refined[side] = ik_refined(ctx.kin[side], goals[k - 1], goals[k], current[side], ctx.max_step)
        if refined[side] is None:
            return f"{why}, also in {REFINE_PARTS} parts ({side} arm)"
    return refined


def follow_from_seeds(
    ctx: ArmContext, targets: dict, seeds: dict, gaps: dict, carried=None, touching=None, max_tries: int = 12
) -> Follow:
    """:func:`follow` from combinations of first solutions; the best failure if none works.

    ``seeds`` maps side -> list of candidate solutions at waypoint 0.
    """
    sides = list(targets)
    if any(not seeds[side] for side in sides):
        side = next(s for s in sides if not seeds[s])
        return Follow(
            False, {}, 0, f"{side} arm: no IK solution at the first waypoint", ErrorCode.UNREACHABLE
        )
    best = None
    for combo in itertools.islice(itertools.product(*(seeds[s] for s in sides)), max_tries):
        result = follow(ctx, targets, dict(zip(sides, combo)), gaps, carried, touching)
        if result.success:
            return result
        if best is None or result.fail_index > best.fail_index:
            best = result
    return best


def escape(ctx: ArmContext, tool: dict, start: dict, gaps: dict, torso: np.ndarray) -> Follow:
    """Cartesian path from a grasp out to its pre-grasp, 1 cm steps: back along -tool x, else up.

    Parameters
    ----------
    tool : dict of str -> (4, 4) ndarray
        Side -> tool pose at the grasp, torso_lift_link.
    start : dict of str -> (7,) ndarray
        Side -> configuration at the grasp.
    gaps : dict of str -> float
        Open finger gaps (m); the fingers must miss the part (no contact is exempt).
    torso : (4, 4) ndarray
        torso_lift_link in the world ("up" is world +z).
    """
    count = round(PRE_GRASP_DISTANCE_M / CARTESIAN_STEP_M) + 1
    distances = np.linspace(0.0, PRE_GRASP_DISTANCE_M, count)
    back = {s: np.stack([offset_along_approach(tool[s], d) for d in distances]) for s in tool}
    result = follow(ctx, back, start, gaps)
    if result.success:
        return result
    up = {s: np.stack([_raised(tool[s], d, torso) for d in distances]) for s in tool}
    lifted = follow(ctx, up, start, gaps)
    return lifted if lifted.success else result


def release_escape(ctx: ArmContext, tool: dict, start: dict, grasps: dict, torso: np.ndarray):
    """:func:`escape` after a release, the fingers opened by each of
    :func:`~pr2_assembly.robot.gripper.release_widths` in turn (widest first, the approach's
    opening): ``(Follow, gaps)`` of the first that gets out, else of the widest. ``grasps``:
    side -> Grasp; the other arguments as :func:`escape`'s."""
    tried, widths = [], {s: release_widths(g) for s, g in grasps.items()}
    for k in range(min(len(w) for w in widths.values())):
        gaps = {s: w[k] for s, w in widths.items()}
        found = escape(ctx, tool, start, gaps, torso)
        if found.success:
            return found, gaps
        tried.append((found, gaps))
    return tried[0]


def _raised(tool_in_torso: np.ndarray, height: float, torso: np.ndarray) -> np.ndarray:
    shift = np.eye(4)
    shift[:3, 3] = torso[:3, :3].T @ np.array([0.0, 0.0, height])
    return shift @ tool_in_torso


def carried_along(name: str, poses: np.ndarray, holders: tuple[str, ...]):
    """``k -> CarriedPart`` for a part following ``poses`` (N, 4, 4) in the given grippers."""
    return lambda k: CarriedPart(name, poses[k], holders)


def part_pose_reachable(task, part_name: str, part_pose: np.ndarray) -> bool:
    """True if a listed grasp of the part has an IK solution at ``part_pose`` (4x4, world).

    A necessary condition for arm planning, cheap enough (~1-2 ms per pose) for an object
    planner to prune poses the arms cannot hold; grasp proposals are not tried.
    """
    kin = _kinematics()
    for grasp in task.part(part_name).grasps:
        target = gripper_poses_in_torso(task, part_pose, grasp)
        for side in ("right", "left") if grasp.arm == "any" else (grasp.arm,):
            if kin[side].ik(target, kin[side].mid).success:
                return True
    return False


@lru_cache(maxsize=1)
def _kinematics() -> dict:
    return {side: ArmKinematics(side) for side in ("right", "left")}
