"""Exact IK along a part path, as the arm planner runs it (no collision checks).

Every IK is seeded with the previous solution and must keep every joint within
``max_joint_step`` of it (no branch jumps), from one of a few first solutions (HOME and
mid-range seeds, then other shoulder-pan branches). Where one step needs more, it is split into
:data:`kinematics.REFINE_PARTS` parts that each must keep within the bound (a near-singular
wrist), as the arm planner does; the track keeps one configuration per pose, so two rows may be
further apart then. Poses are world 4x4 part poses; IK works in ``torso_lift_link``. Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pr2_assembly.arm_planning.arm_types import (
    CARTESIAN_STEP_M,
    DEFAULT_MAX_JOINT_STEP_RAD,
    PRE_GRASP_DISTANCE_M,
)
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.robot.gripper import gripper_poses_in_torso, offset_along_approach
from pr2_assembly.robot.kinematics import (
    REFINE_PARTS,
    ArmKinematics,
    ik_refined,
)
from pr2_assembly.robot.robot_model import home

__all__ = [
    "PathCheck",
    "approach_followed",
    "continuous_track",
    "first_solutions",
    "follow_path",
    "kinematics",
    "longest_track",
]

STEP_SAFETY = 0.9
"""The check accepts joint steps up to this fraction of the arm planner's bound."""


@dataclass(frozen=True)
class PathCheck:
    """Outcome of a follow: success, the first failing pose and why, joint paths per side (the
    prefix that was followed, on failure)."""

    success: bool
    fail_index: int = -1
    reason: str = ""
    q: dict | None = None


@lru_cache(maxsize=1)
def kinematics() -> dict:
    """Side -> :class:`ArmKinematics`, built once."""
    return {side: ArmKinematics(side) for side in ("right", "left")}


def first_solutions(kin: ArmKinematics, target: np.ndarray, current=None) -> list[np.ndarray]:
    """The arm planner's first solutions at a carry's first pose, in its order of trial.

    Seeds: the arm's ``current`` configuration (default HOME), HOME, mid-range; then other
    shoulder-pan branches (:func:`arm_paths.first_solutions`).
    """
    from pr2_assembly.arm_planning.arm_paths import first_solutions as arm_planner_first_solutions

    current = home(kin.side) if current is None else np.asarray(current, dtype=float)
    return arm_planner_first_solutions(kin, target, [current, home(kin.side), kin.mid])


def _next_solution(kin: ArmKinematics, target: np.ndarray, seed: np.ndarray, max_step: float):
    """The IK solution nearest ``seed`` with no joint moving more than ``STEP_SAFETY * max_step``.

    The bound is tightened by :data:`STEP_SAFETY` so that the arm planner's own query (bound
    ``max_step``) never needs a larger step than this check accepted.
    """
    return kin.ik(target, seed, max_joint_step=STEP_SAFETY * max_step)


def _arm_planner_next(kin: ArmKinematics, target: np.ndarray, seed: np.ndarray, max_step: float):
    """The arm planner's own step: full IK nearest the seed, at most ``max_step`` away."""
    return kin.ik(target, seed, max_joint_step=max_step)


def _follow_one(
    kin, targets: np.ndarray, start: np.ndarray, max_step: float, exact: bool = False
) -> PathCheck:
    path, current = [start], start
    step = _arm_planner_next if exact else _next_solution
    for k in range(1, len(targets)):
        result = step(kin, targets[k], current, max_step)
        if result.success:
            current = result.q
        elif result.error_code == ErrorCode.LIMIT_VIOLATION:  # as the arm planner: split the step
            refined = ik_refined(kin, targets[k - 1], targets[k], current, STEP_SAFETY * max_step)
            if refined is None:
                reason = f"{result.message}, also in {REFINE_PARTS} parts"
                return PathCheck(False, k, reason, {kin.side: np.array(path)})
            current = refined[-1]
        else:
            return PathCheck(False, k, result.message, {kin.side: np.array(path)})
        path.append(current)
    return PathCheck(True, q={kin.side: np.array(path)})


def follow_path(
    task, poses: np.ndarray, grasps: dict, current=None, exact: bool = False, accept=None
) -> PathCheck:
    """IK along part poses (N, 4, 4, world) for ``grasps`` (side -> Grasp), as the arm planner does.

    Every arm must follow the whole path from one of its first solutions with joint steps of at
    most the arm planner's bound. ``exact``: each step is the arm planner's own IK query
    (the default is the same query, stricter by :data:`STEP_SAFETY`). The arms
    are independent here (no collision checks), so each side is followed on its own, from its
    first solutions in the arm planner's order (``current``: side -> (7,) configuration the arm
    is in before the step; default HOME), and the first start that works is the one the arm
    planner will use. Returns its joint paths, or the latest failure.

    ``accept(side, track (N, 7)) -> PathCheck`` (one arm): a track it rejects is passed over
    for the next start, as the arm planner passes over a start whose carry collides; when it
    rejects every track that IK follows, its last answer is returned.
    """
    poses = np.asarray(poses, dtype=float)
    joints = {}
    for side, grasp in grasps.items():
        kin = kinematics()[side]
        targets = gripper_poses_in_torso(task, poses, grasp)
        starts = first_solutions(kin, targets[0], (current or {}).get(side))
        if not starts:
            return PathCheck(False, 0, f"{side} arm: no IK solution at the first pose")
        best, rejected = None, None
        for start in starts:
            result = _follow_one(kin, targets, start, DEFAULT_MAX_JOINT_STEP_RAD, exact)
            if not result.success:
                best = result if best is None or result.fail_index > best.fail_index else best
                continue
            verdict = accept(side, result.q[side]) if accept else result
            if verdict.success:
                joints.update(result.q)
                break
            rejected = verdict
        else:
            return rejected or best
    return PathCheck(True, q=joints)


def longest_track(task, poses: np.ndarray, side: str, grasp, current=None, starts=None) -> np.ndarray:
    """The longest prefix (M, 7) of part poses (N, 4, 4) one arm follows from a first solution.

    M = N when the whole path is followed, 0 when the first pose has no IK solution. ``current``
    is the arm's configuration before (the first IK seed, default HOME); ``starts`` replaces the
    first solutions with given configurations at the first pose.
    """
    max_joint_step = DEFAULT_MAX_JOINT_STEP_RAD
    kin = kinematics()[side]
    targets = gripper_poses_in_torso(task, np.asarray(poses, dtype=float), grasp)
    best = np.empty((0, 7))
    for start in first_solutions(kin, targets[0], current) if starts is None else starts:
        track = _follow_one(kin, targets, start, max_joint_step).q[side]
        best = track if len(track) > len(best) else best
        if len(best) == len(targets):
            break
    return best


def continuous_track(kin: ArmKinematics, targets, start: np.ndarray) -> np.ndarray | None:
    """The track (N, 7) one arm follows along tool poses (N, 4, 4, torso_lift_link) from
    ``start`` (7,) as the arm planner follows it (nearest solutions, joint steps within its
    bound, a near-singular step split), or None where it breaks off."""
    found = _follow_one(kin, np.asarray(targets, dtype=float), start, DEFAULT_MAX_JOINT_STEP_RAD)
    return found.q[kin.side] if found.success else None


def approach_followed(kin: ArmKinematics, tool: np.ndarray, start: np.ndarray) -> bool:
    """True if the arm at ``start`` (7,), the tool at ``tool`` (4, 4, torso_lift_link), backs
    the tool out along its -x to the pre-grasp continuously (the approach, IK only): a start
    whose pre-grasp lies past a joint limit on its branch cannot be reached from it."""
    count = round(PRE_GRASP_DISTANCE_M / CARTESIAN_STEP_M) + 1
    back = np.stack([offset_along_approach(tool, d) for d in np.linspace(0.0, PRE_GRASP_DISTANCE_M, count)])
    return continuous_track(kin, back, start) is not None
