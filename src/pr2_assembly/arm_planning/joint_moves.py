"""Collision-free joint-space moves of one or two arms.

A move is a straight line in joint space when it is collision-free at
:data:`JOINT_CHECK_STEP_RAD`, else OMPL RRTConnect in the 7-D (one arm) or 14-D (two arms)
joint space. Joint arrays are (N, 7) per arm, in chain order, right-arm columns first; rad.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from pr2_assembly.arm_planning.arm_paths import ArmContext
from pr2_assembly.arm_planning.arm_types import JOINT_CHECK_STEP_RAD
from pr2_assembly.model import work_clock

TIMING_STEP_RAD = 0.05
"""Joint-space moves are resampled this finely so finite-difference timing stays faithful."""


def _split(x: np.ndarray, sides) -> dict:
    return {side: x[7 * i : 7 * (i + 1)] for i, side in enumerate(sides)}


def _segment_clear(check, a: np.ndarray, b: np.ndarray) -> bool:
    steps = max(1, math.ceil(np.max(np.abs(b - a)) / JOINT_CHECK_STEP_RAD))
    return all(check(a + (b - a) * (i / steps)) for i in range(1, steps + 1))


def resample(path: np.ndarray, max_step: float) -> np.ndarray:
    """Insert points on each straight joint segment so no joint moves more than ``max_step``."""
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        steps = max(1, math.ceil(np.max(np.abs(b - a)) / max_step - 1e-9))
        out.extend(a + (b - a) * (i / steps) for i in range(1, steps + 1))
    return np.array(out)


def joint_move(ctx: ArmContext, q_from: dict, q_to: dict, gaps: dict) -> tuple[np.ndarray | None, str]:
    """A collision-free joint path between two configurations of the moving arms.

    Parameters
    ----------
    q_from, q_to : dict of str -> (7,) ndarray
        Side -> start and goal configurations (same sides, right first).
    gaps : dict of str -> float
        Finger openings (m) during the move.

    Returns
    -------
    path : (M, 7 * sides) ndarray or None
        Waypoints, right-arm columns first, resampled at ``min(max_step, TIMING_STEP_RAD)``.
    reason : str
        Why no path was found ("" on success).
    """
    sides = list(q_from)
    start = np.concatenate([q_from[s] for s in sides])
    goal = np.concatenate([q_to[s] for s in sides])

    def check(x: np.ndarray) -> bool:
        # ctx.checker.check ticks the work clock: the searches below stop by that count
        parts = _split(x, sides)
        return not ctx.checker.check({s: (parts[s], gaps[s]) for s in sides})

    for name, x in (("start", start), ("goal", goal)):
        if not check(x):
            parts = _split(x, sides)
            return None, f"{name} in collision: " + ctx.checker.check({s: (parts[s], gaps[s]) for s in sides})
    if _segment_clear(check, start, goal):
        path = np.array([start, goal])
    else:
        path = _ompl_path(ctx, sides, start, goal, check)
        if path is None:
            return None, f"RRTConnect found no joint path in {ctx.time_budget_s:.1f} s of work"
    return resample(path, min(ctx.max_step, TIMING_STEP_RAD)), ""


def _bounds(ctx: ArmContext, sides, start, goal) -> tuple[np.ndarray, np.ndarray]:
    lower = np.concatenate([ctx.kin[s].lower for s in sides])
    upper = np.concatenate([ctx.kin[s].upper for s in sides])
    free = ~np.isfinite(lower)
    lower[free] = np.minimum(start, goal)[free] - math.pi
    upper[free] = np.maximum(start, goal)[free] + math.pi
    return np.minimum(lower, np.minimum(start, goal)), np.maximum(upper, np.maximum(start, goal))


SEARCH_CHECK_STEP_RAD = 0.1
"""Motion check step (rad) of the first RRTConnect search and its shortcuts. The padded arm keeps
a margin, so a path found at this step nearly always passes the final check at
:data:`JOINT_CHECK_STEP_RAD`; searching at the fine step took five times the collision checks
(table: 8,000 of the arm planner's 18,000 checks went into two joint moves)."""


@work_clock.one_search_at_a_time
def _ompl_path(ctx: ArmContext, sides, start, goal, check) -> np.ndarray | None:
    """RRTConnect between two joint vectors; the shortened path, verified at fine resolution.

    The first try searches and shortens with motions checked every :data:`SEARCH_CHECK_STEP_RAD`,
    the second (when the first finds nothing or its path fails the fine check) every
    :data:`JOINT_CHECK_STEP_RAD`; each gets half the time budget, in work seconds
    (:mod:`pr2_assembly.model.work_clock`: the same path on any machine).
    """
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    lower, upper = _bounds(ctx, sides, start, goal)
    dim = len(start)
    steps = (SEARCH_CHECK_STEP_RAD, JOINT_CHECK_STEP_RAD)
    for attempt, step in enumerate(steps):
        _seed_ompl(ou, ctx.seed + 1 + attempt)
        space = ob.RealVectorStateSpace(dim)
        bounds = ob.RealVectorBounds(dim)
        for i in range(dim):
            bounds.setLow(i, float(lower[i]))
            bounds.setHigh(i, float(upper[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(lambda state: bool(check(np.array([state[i] for i in range(dim)]))))
        setup.setStartAndGoalStates(_state(space, start), _state(space, goal))
        info = setup.getSpaceInformation()
        info.setStateValidityCheckingResolution(step / space.getMaximumExtent())
        setup.setPlanner(og.RRTConnect(info))
        if work_clock.solve(setup, ctx.time_budget_s / len(steps)) and setup.haveExactSolutionPath():
            path = _shortened(og.PathSimplifier(info), setup.getSolutionPath(), dim)
            if all(_segment_clear(check, a, b) for a, b in itertools.pairwise(path)):
                return path
    return None


def _shortened(simplifier, path, dim: int) -> np.ndarray:
    """OMPL's vertex reduction and rope shortcuts (no B-spline pass: the timing fits splines
    through the waypoints anyway); as long a path as ``simplify`` gives at a third of its checks."""
    simplifier.reduceVertices(path)
    simplifier.ropeShortcutPath(path)
    return np.array([[s[i] for i in range(dim)] for s in path.getStates()])


def _seed_ompl(ou, seed: int) -> None:
    """Seed OMPL's seed generator; RNGs allocated afterwards (planner, sampler) follow it.

    OMPL logs an error when a seed is set after its first RNG exists, although later RNGs do use
    it, so the log is silenced for the call.
    """
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL rejects 0
    finally:
        ou.setLogLevel(ou.LOG_WARN)


def _state(space, values):
    state = space.allocState()
    for i, value in enumerate(values):
        state[i] = float(value)
    return state
