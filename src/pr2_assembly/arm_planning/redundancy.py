"""Redundancy resolution along a tool path: the free joint chosen so the arm stays continuous.

The PR2 arm has 7 joints for the 6-D tool pose; the closed-form IK takes the shoulder pan as
its free angle. :func:`arm_paths.follow` takes at each waypoint the solution nearest the one
before, so the pan drifts wherever it is locally nearest: into a branch that ends a few
waypoints on at a joint limit (the next solution is a jump of a radian or more, the paper's
"IK jumping between -pi and pi"), in a collision, or where the tool has no solution left on it.
A start can also carry the whole path and yet have no approach: its pre-grasp lies past a joint
limit (the cabinet's door held 45 deg down: the elbow-down branch's wrist flex leaves its range
5 cm back along the approach).

:func:`resolve` keeps every continuous branch alive at once. Each waypoint is a layer of the IK
solutions on a shoulder-pan grid (:data:`PAN_STEP_RAD`); a solution is kept when it is within
``max_step`` of a kept solution of the layer before (continuous joints compared modulo 2 pi and
unwrapped to it, so nothing jumps by 2 pi) and ``free`` accepts it, one a :data:`CELL_RAD`
cell. The search fails only where no kept solution goes on, and the track it returns is traced
back from the first kept solution of the last layer that ``finish`` accepts.
:func:`approach_starts` gives it the starts: the collision-free solutions at the first waypoint
whose Cartesian approach the arm follows.
Joint arrays are (N, 7) in chain order; poses (4, 4) in torso_lift_link; units m, rad.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning.arm_paths import Follow, carried_along, escape, release_escape
from pr2_assembly.arm_planning.arm_types import JOINT_CHECK_STEP_RAD
from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.robot.gripper import gripper_poses_in_torso, open_width

PAN_STEP_RAD = 0.01
"""Shoulder-pan grid of a layer: near the reach's edge the feasible pans of a pose are a few
hundredths of a radian wide (a 0.05 rad grid lost the cabinet door's turn)."""
ROUND = 9  # distances are rounded before they are sorted (ties must not hang on float bits)
CELL_RAD = 0.1
"""A layer keeps one solution (the nearest its parent) per cell of this size in joint space: the
pan grid's neighbours on one branch differ by hundredths, other branches by far more, and the
collision checks of the near-duplicates were most of the search's time."""


def _steps(candidates: np.ndarray, previous: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """(C, P) largest joint change from each previous solution to each candidate."""
    delta = np.abs(candidates[:, None, :] - previous[None, :, :])
    wrapped = delta[..., continuous]
    delta[..., continuous] = np.abs((wrapped + np.pi) % (2.0 * np.pi) - np.pi)
    return np.round(delta.max(axis=-1), ROUND)


def _unwrapped(q: np.ndarray, parent: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """``q`` with its continuous joints moved by whole turns to lie nearest ``parent``'s."""
    out = q.copy()
    diff = q[continuous] - parent[continuous]
    out[continuous] = parent[continuous] + (diff + np.pi) % (2.0 * np.pi) - np.pi
    return out


def _layer(kin, target, previous: np.ndarray, max_step: float, free, k: int, pan_step: float):
    """(kept solutions (K, 7), parent index of each) at waypoint ``k``; K = 0 when none goes on."""
    found = kin.ik_all(target, previous[0], pan_step=pan_step)
    if not found:
        return np.empty((0, 7)), []
    candidates = np.array(found)
    steps = _steps(candidates, previous, kin.continuous)
    parents = steps.argmin(axis=1)
    nearest = steps[np.arange(len(candidates)), parents]
    order = [i for i in np.argsort(nearest, kind="stable") if nearest[i] <= max_step]
    kept, kept_parents, cells = [], [], set()
    for i in order:
        q = _unwrapped(candidates[i], previous[parents[i]], kin.continuous)
        cell = tuple(np.floor(np.round(q / CELL_RAD, ROUND)).astype(int))
        if cell in cells:  # a kept solution this close already carries the branch on
            continue
        if free(k, q, previous[parents[i]]):
            cells.add(cell)
            kept.append(q)
            kept_parents.append(int(parents[i]))
    return np.array(kept).reshape(-1, 7), kept_parents


def resolve(
    kin, targets, starts, max_step: float, free, finish=None, pan_step: float = PAN_STEP_RAD, deadline=None
) -> Follow:
    """A continuous track of one arm along tool poses, the free joint chosen along the whole path.

    Parameters
    ----------
    kin : ArmKinematics
    targets : (N, 4, 4) ndarray
        Tool poses in torso_lift_link.
    starts : sequence of (7,) ndarray
        Configurations at waypoint 0 (already accepted). Their order only breaks ties: a
        solution's parent is the nearest kept solution before it, the earlier one on a tie.
    max_step : float
        Largest joint change between two waypoints (rad).
    free : callable
        ``(k, q, parent) -> bool``: the configuration is allowed at waypoint ``k``, reached from
        ``parent`` (7,) at waypoint ``k - 1`` (collision-free there and on the way).
    finish : callable, optional
        ``q -> bool``: the last configuration is acceptable (e.g. the gripper can retreat).
    deadline : float, optional
        Work clock time (s, :mod:`pr2_assembly.model.work_clock`: IK calls and collision
        checks counted) by which the search ends (checked at each layer and each end).

    Returns
    -------
    Follow
        ``q`` {kin.side: (N, 7)} on success; else ``fail_index`` the first waypoint no kept
        solution reaches (N - 1 when ``finish`` refused every end), UNREACHABLE, or TIMEOUT
        at the waypoint where the deadline passed.
    """
    if len(starts) == 0:
        return Follow(False, {}, 0, f"{kin.side} arm: no start", ErrorCode.UNREACHABLE)
    layers, parents = [np.asarray(starts, dtype=float).reshape(-1, 7)], [[]]
    for k in range(1, len(targets)):
        if _late(deadline):
            return _timeout(kin, k)
        kept, kept_parents = _layer(kin, targets[k], layers[-1], max_step, free, k, pan_step)
        if not len(kept):
            reason = f"{kin.side} arm: no continuous branch reaches dense pose {k}"
            return Follow(False, {}, k, reason, ErrorCode.UNREACHABLE)
        layers.append(kept)
        parents.append(kept_parents)
    last = len(targets) - 1
    end = None
    for j, q in enumerate(layers[-1]):  # the first accepted end (each check may be a retreat)
        if _late(deadline):
            return _timeout(kin, last)
        if finish is None or finish(q):
            end = j
            break
    if end is None:
        return Follow(False, {}, last, f"{kin.side} arm: no end of a branch finishes", ErrorCode.UNREACHABLE)
    track, j = [], end
    for k in range(len(layers) - 1, -1, -1):
        track.append(layers[k][j])
        j = parents[k][j] if k else j
    return Follow(True, {kin.side: np.array(track[::-1])})


def _late(deadline) -> bool:
    work_clock.check_wall()
    return deadline is not None and work_clock.units() > deadline


def _timeout(kin, k: int) -> Follow:
    reason = f"{kin.side} arm: free joint resolution out of time at dense pose {k}"
    return Follow(False, {}, k, reason, ErrorCode.TIMEOUT)


def approach_starts(ctx, side: str, target: np.ndarray, current, free0, open_gap: float, torso):
    """Solutions at a carry's first tool pose (4, 4) from which the gripper gets in.

    Every solution on the pan grid, nearest ``current`` (7,) first, that ``free0(q)`` accepts
    (collision-free holding the part) and from which :func:`arm_paths.escape` backs the open
    gripper (``open_gap`` m) out to the pre-grasp: the approach, played backwards.
    """
    kin = ctx.kin[side]
    found = kin.ik_all(target, current, pan_step=PAN_STEP_RAD)
    order = np.argsort([round(float(np.max(np.abs(q - current))), ROUND) for q in found], kind="stable")
    starts = []
    for i in order:
        q = found[i]
        if free0(q) and escape(ctx, {side: target}, {side: q}, {side: open_gap}, torso).success:
            starts.append(q)
    return starts


def resolved_follow(
    ctx, side: str, targets, starts, gap: float, carried=None, finish=None, deadline=None
) -> Follow:
    """:func:`resolve` with the arm planner's collision check (the part attached, fingers at
    ``gap`` m) as a :class:`Follow` of ``side``: at each waypoint and along the straight chord
    from its parent every :data:`JOINT_CHECK_STEP_RAD` (the part at the waypoint's pose), which
    the controller's spline between waypoints stays near; ``deadline`` as :func:`resolve`'s."""

    def clear(k: int, q: np.ndarray) -> bool:
        return not ctx.checker.check({side: (q, gap)}, carried(k) if carried else None)

    def free(k: int, q: np.ndarray, parent: np.ndarray) -> bool:
        if not clear(k, q):
            return False
        parts = int(np.ceil(np.max(np.abs(q - parent)) / JOINT_CHECK_STEP_RAD - 1e-9))
        return all(clear(k, parent + (q - parent) * (i / parts)) for i in range(1, parts))

    if not len(starts):
        reason = f"{side} arm: no start whose approach the arm follows (free joint resolved along the path)"
        return Follow(False, {}, 0, reason, ErrorCode.UNREACHABLE)
    found = resolve(ctx.kin[side], targets, starts, ctx.max_step, free, finish, deadline=deadline)
    if not found.success:
        reason = f"{found.reason} (free joint resolved along the path)"
        return Follow(False, {}, found.fail_index, reason, found.code)
    return found


def resolved_carry(scene, part: str, dense, side: str, grasp, hold: bool = False, deadline=None) -> Follow:
    """A one-arm carry of ``part`` along part poses ``dense`` (N, 4, 4, world) by ``grasp``, the
    free joint resolved along the path: from the starts whose approach the arm follows to an end
    from which the gripper lets go and retreats (:func:`arm_paths.release_escape`, the part left
    at ``dense[-1]``; ``hold``: any end, the part stays in hand).

    ``scene`` has the arm planner's ``task``, ``ctx`` (its checker holds the part at ``dense[0]``
    and the idle arm as an obstacle), ``torso`` (4, 4) and ``q`` (side -> (7,) current
    configuration): the arm planner's state or the object planner's :class:`ArmScene`;
    ``deadline``: work clock time by which it ends (a TIMEOUT Follow then).
    """
    ctx, checker = scene.ctx, scene.ctx.checker
    targets = gripper_poses_in_torso(scene.task, dense, grasp)
    carried = carried_along(part, dense, (side,))

    def holds_first(q: np.ndarray) -> bool:
        return not checker.check({side: (q, grasp.width)}, carried(0))

    def retreats(q: np.ndarray) -> bool:
        checker.set_part_pose(part, dense[-1])
        try:
            found, _ = release_escape(ctx, {side: targets[-1]}, {side: q}, {side: grasp}, scene.torso)
        finally:  # the scene holds the part at the carry's start for the other checks
            checker.set_part_pose(part, dense[0])
        return found.success

    current = np.asarray(scene.q[side], dtype=float)
    starts = approach_starts(ctx, side, targets[0], current, holds_first, open_width(grasp), scene.torso)
    finish = None if hold else retreats
    return resolved_follow(ctx, side, targets, starts, grasp.width, carried, finish, deadline)
