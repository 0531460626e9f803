"""A collision-free drive of the holonomic base between two planar poses, timed within its limits.

The PR2 base moves in any direction while it turns, so the configuration space is SE(2) with
straight edges: OMPL's ``SE2StateSpace`` interpolates x, y linearly and yaw the short way
round (``ReedsSheppStateSpace`` would model a car, which the PR2 is not). RRTConnect finds a
path, the PathSimplifier shortens it, and each edge is then driven rest to rest with one
trapezoidal profile shared by translation and rotation, so both stay inside
:data:`pr2_assembly.robot.base.BASE_LIMITS` (the straight edge is followed exactly).
Poses are ``(x, y, yaw)`` in m and rad in the world frame; times in s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.robot.base import BASE_LIMITS, BaseLimits, planar_distance, wrap_angle

SAMPLE_S = 0.05
"""Time step of the timed trajectory (the simulator interpolates between samples)."""
CHECK_STEP_M = 0.01
"""Largest motion of any point of the body between two validity checks (m)."""


@dataclass(frozen=True, eq=False)
class BaseTrajectory:
    """A timed base drive: ``times`` (N,) s from 0, ``positions`` and ``velocities`` (N, 3).

    Columns are x (m), y (m), yaw (rad, unwrapped along the drive) and their rates.
    ``waypoints`` (M, 3) are the corners of the straight-edge path.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    waypoints: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    @property
    def length_m(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.waypoints[:, :2], axis=0), axis=1)))


def _ompl():
    from ompl import base, geometric, util

    util.setLogLevel(util.LOG_WARN)
    return base, geometric, util


def _space(bounds_xy):
    base, _, _ = _ompl()
    space = base.SE2StateSpace()
    bounds = base.RealVectorBounds(2)
    for axis in range(2):
        bounds.setLow(axis, float(bounds_xy[0][axis]))
        bounds.setHigh(axis, float(bounds_xy[1][axis]))
    space.setBounds(bounds)
    return space


def _state(space, pose):
    state = space.allocState()
    state.setX(float(pose[0]))
    state.setY(float(pose[1]))
    state.setYaw(float(wrap_angle(pose[2])))
    return state


@work_clock.one_search_at_a_time
def plan_path(
    valid: Callable[[float, float, float], bool],
    start,
    goal,
    bounds_xy,
    *,
    radius_m: float,
    time_budget_s: float = 2.0,
    seed: int = 0,
    check_step_m: float = CHECK_STEP_M,
) -> np.ndarray | None:
    """Straight-edge SE(2) path (M, 3) from ``start`` to ``goal`` (x, y, yaw), or None.

    ``valid(x, y, yaw)`` is one collision query of the robot body; ``radius_m`` is the body's
    largest distance from the base origin (it sets the checking resolution so that no point
    moves more than ``check_step_m`` between checks); ``bounds_xy`` = (lower (2,), upper (2,)).
    ``time_budget_s`` is work seconds (:mod:`pr2_assembly.model.work_clock`: checks counted, so
    the same seed drives the same path on any machine); raises WallCapError past a wall cap.
    """
    _, geometric, util = _ompl()
    util.setLogLevel(util.LOG_NONE)
    util.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # before anything allocates an RNG
    util.setLogLevel(util.LOG_WARN)
    space = _space(bounds_xy)
    setup = geometric.SimpleSetup(space)

    def checked(s) -> bool:
        work_clock.tick()
        return bool(valid(s.getX(), s.getY(), s.getYaw()))

    setup.setStateValidityChecker(checked)
    extent = space.getMaximumExtent()
    setup.getSpaceInformation().setStateValidityCheckingResolution(check_step_m / (extent * (1 + radius_m)))
    setup.setStartAndGoalStates(_state(space, start), _state(space, goal))
    setup.setPlanner(geometric.RRTConnect(setup.getSpaceInformation()))
    with work_clock.capped_call(time_budget_s, "base drive planning"):
        work_clock.solve(setup, float(time_budget_s))
    if not setup.haveExactSolutionPath():
        return None
    path = setup.getSolutionPath()
    geometric.PathSimplifier(setup.getSpaceInformation()).simplifyMax(path)
    states = [path.getState(i) for i in range(path.getStateCount())]
    return _unwrapped(np.array([(s.getX(), s.getY(), s.getYaw()) for s in states]), start)


def _unwrapped(path: np.ndarray, start) -> np.ndarray:
    """Yaw made continuous along the path, starting at the caller's ``start`` yaw."""
    out = path.copy()
    out[0, 2] = float(start[2])
    for i in range(1, len(out)):
        out[i, 2] = out[i - 1, 2] + wrap_angle(path[i, 2] - path[i - 1, 2])
    return out


def _fraction(t: float, total: float) -> tuple[float, float]:
    """Position fraction in [0, 1] and its rate (1/s) at ``t`` of a trapezoid with thirds.

    Accelerate for ``total / 3``, cruise, brake for ``total / 3``: the peak rate is
    ``1.5 / total`` and the acceleration ``4.5 / total**2`` (fractions of the edge).
    """
    ramp = total / 3.0
    peak, accel = 1.5 / total, 4.5 / (total * total)
    if t < ramp:
        return 0.5 * accel * t * t, accel * t
    if t > total - ramp:
        rest = total - t
        return 1.0 - 0.5 * accel * rest * rest, accel * rest
    return 0.5 * accel * ramp * ramp + peak * (t - ramp), peak


def edge_duration(a, b, limits: BaseLimits = BASE_LIMITS) -> float:
    """Shortest time (s) of the edge ``a`` -> ``b`` with the :func:`_fraction` profile in the limits.

    Translation and rotation share the profile, so the edge stays straight in SE(2); each axis
    needs ``1.5 d / T <= v_max`` and ``4.5 d / T**2 <= a_max``.
    """
    distance, turn = planar_distance(a, b)
    need = 0.0
    for amount, v, acc in (
        (distance, limits.linear_velocity, limits.linear_acceleration),
        (turn, limits.angular_velocity, limits.angular_acceleration),
    ):
        need = max(need, 1.5 * amount / v, math.sqrt(4.5 * amount / acc))
    return need


def time_parameterize(
    waypoints: np.ndarray, limits: BaseLimits = BASE_LIMITS, sample_s: float = SAMPLE_S
) -> BaseTrajectory:
    """Sample the straight-edge path (M, 3), each edge rest to rest, about every ``sample_s`` s.

    Each edge turns the short way round (the yaw of the samples is continuous from the first).
    The simulator interpolates linearly between samples, so a drive holding a part is sampled
    finely (the velocity steps at the samples are what the grasp feels).
    """
    waypoints = np.asarray(waypoints, dtype=float)
    waypoints = _unwrapped(waypoints, waypoints[0])
    times, positions, velocities, offset = [0.0], [waypoints[0]], [np.zeros(3)], 0.0
    for a, b in itertools.pairwise(waypoints):
        total = edge_duration(a, b, limits)
        if total <= 1e-9:
            continue
        count = max(2, math.ceil(total / sample_s))
        for k in range(1, count + 1):
            t = total * k / count
            s, rate = _fraction(t, total)
            times.append(offset + t)
            positions.append(a + s * (b - a))
            velocities.append(rate * (b - a))
        offset += total
    return BaseTrajectory(np.array(times), np.array(positions), np.array(velocities), waypoints)
