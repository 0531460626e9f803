"""Trajectory requests for the simulated arms: validation before anything moves, and sampling.

A request is any object shaped like :class:`~pr2_assembly.arm_planning.timing.JointTrajectory`
(``joint_names``, ``times`` (N,) s from start, ``positions`` (N, J) rad, optional ``velocities``
(N, J) rad/s; accelerations are not used). Between waypoints the targets follow a cubic Hermite
spline (linear without velocities), as ROS joint trajectory controllers interpolate. Units: rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.robot import robot_model
from pr2_assembly.simulation.sim_robot import TORSO_JOINT, SimRobot


@dataclass(frozen=True)
class ExecutionResult:
    """Outcome of a trajectory (FollowJointTrajectory-like); a failure is a value, not an exception.

    ``max_tracking_error_rad``: max over time and all 14 arm joints (commanded or holding) of
    ``|q_des - q|``; ``final_error_rad``: the same at the last sample; ``slipped_parts``: parts whose
    grasp broke during the trajectory.
    """

    success: bool
    message: str
    error_code: ErrorCode
    max_tracking_error_rad: float
    final_error_rad: float
    duration_s: float
    slipped_parts: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Plan:
    """A validated trajectory: robot joint indices (J,), times (N,) s, positions and velocities (N, J)."""

    index: np.ndarray
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray | None


def _array(value, shape_desc: str, field_name: str, ndim: int) -> np.ndarray:
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise RequestError(f"trajectory {field_name}: not numeric") from None
    if out.ndim != ndim:
        raise RequestError(f"trajectory {field_name}: expected {shape_desc}, got shape {out.shape}")
    if not np.all(np.isfinite(out)):
        raise RequestError(f"trajectory {field_name}: NaN or inf")
    return out


def check_trajectory(traj, robot: SimRobot, start_tolerance: float) -> Plan:
    """Validate a ``JointTrajectory``-like object (joint_names, times, positions[, velocities]).

    Raises
    ------
    RequestError
        Unknown or repeated joint names, bad shapes, NaN/inf, times not increasing from >= 0,
        positions outside the soft limits (continuous joints exempt), speeds over the URDF limit,
        a moving torso, or a first point at t = 0 away from the current targets.
    """
    names = tuple(getattr(traj, "joint_names", ()) or ())
    if not names or len(set(names)) != len(names):
        raise RequestError(f"trajectory joint_names: empty or repeated names {names}")
    times = _array(traj.times, "(N,)", "times", 1)
    positions = _array(traj.positions, "(N, J)", "positions", 2)
    if positions.shape != (times.size, len(names)) or times.size == 0:
        raise RequestError(
            f"trajectory positions: shape {positions.shape}, expected ({times.size}, {len(names)})"
        )
    if times[0] < 0.0 or np.any(np.diff(times) <= 0.0):
        raise RequestError("trajectory times: must start at >= 0 s and increase strictly")
    velocities = getattr(traj, "velocities", None)
    if velocities is not None and np.size(velocities):
        velocities = _array(velocities, "(N, J)", "velocities", 2)
        if velocities.shape != positions.shape:
            raise RequestError(f"trajectory velocities: shape {velocities.shape}, expected {positions.shape}")
    else:
        velocities = None
    keep = _check_names(names, positions, robot)
    for column in keep:
        check_limits(
            names[column], positions[:, column], None if velocities is None else velocities[:, column]
        )
    index = np.array([robot.index[names[c]] for c in keep], dtype=int)
    plan = Plan(index, times, positions[:, keep], None if velocities is None else velocities[:, keep])
    if times[0] == 0.0 and index.size:
        offset = np.abs(plan.positions[0] - robot.hold[index])
        if offset.max() > start_tolerance:
            worst = robot.joint_names[index[int(np.argmax(offset))]]
            raise RequestError(
                f"trajectory positions[0]: {worst} is {offset.max():.3f} rad from the current state"
            )
    return plan


def _check_names(names, positions, robot: SimRobot) -> list[int]:
    keep = []
    for column, name in enumerate(names):
        if name == TORSO_JOINT:
            if np.abs(positions[:, column] - robot.torso_height).max() > 1e-3:
                where = f"{robot.torso_height:.3f} m"
                raise RequestError(
                    f"trajectory {name}: arm trajectories keep the torso at {where} (use execute_base)"
                )
        elif name not in robot.index:
            raise RequestError(f"trajectory joint_names: unknown arm joint {name!r}")
        else:
            keep.append(column)
    return keep


def check_limits(name: str, values: np.ndarray, speeds: np.ndarray | None) -> None:
    limits = robot_model.joint_limits(name)
    if not limits.continuous and (values.min() < limits.lower - 1e-6 or values.max() > limits.upper + 1e-6):
        bad = values.min() if values.min() < limits.lower else values.max()
        raise RequestError(
            f"trajectory positions: {name} = {bad:.4f} rad outside [{limits.lower:.4f}, {limits.upper:.4f}]",
            ErrorCode.LIMIT_VIOLATION,
        )
    if speeds is not None and np.abs(speeds).max() > 1.01 * limits.velocity:
        raise RequestError(
            f"trajectory velocities: {name} {np.abs(speeds).max():.3f} rad/s over {limits.velocity:.3f}",
            ErrorCode.LIMIT_VIOLATION,
        )


CHUNK_STEPS = 1000  # targets are sampled this many physics steps at a time (constant memory)


def check_size(traj, max_duration_s: float, max_points: int) -> None:
    """Refuse a trajectory of more than ``max_points`` points or lasting over ``max_duration_s`` (s).

    Checked first: the samples of a valid but endless goal would fill the simulator's memory.
    """
    times = getattr(traj, "times", ())
    check_point_count(len(times), max_points)
    last = float(times[-1]) if len(times) else 0.0
    if math.isfinite(last) and last > max_duration_s:  # NaN and inf: check_trajectory names them
        raise RequestError(
            f"trajectory times: lasts {last:.1f} s, more than the simulator's max_trajectory_duration_s"
            f" ({max_duration_s:g} s)",
            ErrorCode.LIMIT_VIOLATION,
        )


def check_point_count(count: int, max_points: int) -> None:
    """Refuse more than ``max_points`` trajectory points (before converting them)."""
    if count > max_points:
        raise RequestError(
            f"trajectory points: {count:,} points, more than the simulator's max_trajectory_points"
            f" ({max_points:,})",
            ErrorCode.LIMIT_VIOLATION,
        )


def check_for(sim, traj) -> Plan:
    """:func:`check_size` and :func:`check_trajectory` with ``sim``'s settings."""
    s = sim.settings
    check_size(traj, s.max_trajectory_duration_s, s.max_trajectory_points)
    return check_trajectory(traj, sim.robot, s.start_tolerance_rad)


def _from_start(plan: Plan, start: np.ndarray) -> Plan:
    """A first point later than t = 0 is reached from ``start`` (J,), at rest, as ROS controllers do."""
    if plan.times[0] <= 0.0:
        return plan
    v = plan.velocities
    return Plan(
        plan.index,
        np.concatenate([[0.0], plan.times]),
        np.vstack([start, plan.positions]),
        None if v is None else np.vstack([np.zeros_like(start), v]),
    )


def sample_at(plan: Plan, t: np.ndarray) -> np.ndarray:
    """Targets (M, J) at times ``t`` (M,) s: cubic Hermite (linear without speeds), held after the end."""
    times, q, v = plan.times, plan.positions, plan.velocities
    if times.size == 1:
        return np.repeat(q[:1], len(t), axis=0)
    t = np.minimum(t, times[-1])
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    dt = (times[seg + 1] - times[seg])[:, None]
    s = ((t - times[seg])[:, None]) / dt
    q0, q1 = q[seg], q[seg + 1]
    if v is None:
        return q0 + s * (q1 - q0)
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * q0 + h10 * dt * v[seg] + h01 * q1 + h11 * dt * v[seg + 1]


def step_count(plan: Plan, step_s: float) -> int:
    """Physics steps ``n`` with ``n h >= duration`` (at least one)."""
    return max(1, math.ceil(plan.times[-1] / step_s - 1e-9))


def sample_plan(plan: Plan, start: np.ndarray, step_s: float) -> np.ndarray:
    """Targets (n + 1, J) at t = 0, h, ..., n h >= duration, all at once (for tests and plots;
    execution samples chunk by chunk, see :class:`Targets`). A first point later than t = 0 is
    reached from ``start`` (J,), at rest."""
    plan = _from_start(plan, start)
    return sample_at(plan, np.arange(step_count(plan, step_s) + 1) * step_s)


class Targets:
    """The commanded positions of all 14 arm joints on the step grid, :data:`CHUNK_STEPS` at a time.

    Each plan is sampled from its start on; joints no plan commands, and a plan's joints after its
    end, hold. Memory does not grow with the duration (a 10 min goal samples 600,000 steps).
    """

    def __init__(self, plans, hold: np.ndarray, step_s: float):
        self.plans = [_from_start(p, hold[p.index]) for p in plans]
        self.hold, self.step_s = hold.copy(), step_s
        self.steps = max((step_count(p, step_s) for p in self.plans), default=1)

    def chunks(self):
        """Yield ``(k0, block)``: targets (m + 1, 14) at steps k0, ..., k0 + m (consecutive
        chunks share their boundary row, so each step has its target and the next)."""
        for first in range(0, self.steps, CHUNK_STEPS):
            k = np.arange(first, min(first + CHUNK_STEPS, self.steps) + 1)
            block = np.repeat(self.hold[None, :], len(k), axis=0)
            for plan in self.plans:
                block[:, plan.index] = sample_at(plan, k * self.step_s)
            yield first, block


def execute(sim, trajectories) -> ExecutionResult:
    """Validate ``trajectories`` (disjoint joints), then track them together on ``sim``.

    Every step the motors get ``v = (q_des(t+h) - q_des(t)) / h + kp (q_des(t) - q)``. A tracking
    error above ``settings.path_tolerance_rad`` aborts (the arms then hold where they are).
    """
    plans = [check_for(sim, t) for t in trajectories]
    used = np.concatenate([p.index for p in plans]) if plans else np.zeros(0, int)
    if used.size != np.unique(used).size:
        raise RequestError("execute_many: two trajectories command the same joint")
    sides = {side for side, arm in sim.robot.arms.items() if sim.robot.index[arm.joint_names[0]] in used}
    with sim.arm_sleep.driving(sides):  # a sleeping arm is kinematic: it must be dynamic to be driven
        return _track(sim, Targets(plans, sim.robot.hold, sim.settings.step_s))


def _track(sim, targets: Targets) -> ExecutionResult:
    h, robot, limit = sim.settings.step_s, sim.robot, sim.settings.path_tolerance_rad
    slips_before, worst, err = len(sim.slips), 0.0, 0.0
    for first, block in targets.chunks():
        feed = np.diff(block, axis=0) / h
        for i in range(1, len(block)):
            robot.drive(block[i - 1], feed[i - 1])
            sim.physics_step()
            err = float(np.abs(robot.q - block[i]).max())
            worst = max(worst, err)
            if err > limit:
                return _aborted(sim, block[i], (first + i) * h, (worst, err), slips_before)
        last = block[-1]
    robot.hold = last.copy()
    slipped, duration = _slipped_since(sim, slips_before), targets.steps * h
    if slipped:
        message = f"{', '.join(slipped)} slipped from the gripper"
        return ExecutionResult(False, message, ErrorCode.SLIPPED, worst, err, duration, slipped)
    return ExecutionResult(True, "trajectory executed", ErrorCode.SUCCESS, worst, err, duration)


def _aborted(sim, target: np.ndarray, t: float, errors: tuple, slips_before: int) -> ExecutionResult:
    """The path tolerance was violated at time ``t`` (s): hold where the arms are."""
    robot, (worst, err) = sim.robot, errors
    robot.hold = robot.q.copy()
    name = robot.joint_names[int(np.argmax(np.abs(robot.q - target)))]
    message = f"path tolerance violated on {name} ({err:.3f} rad) at {t:.3f} s"
    slipped = _slipped_since(sim, slips_before)
    return ExecutionResult(False, message, ErrorCode.EXECUTION_FAILED, worst, err, t, slipped)


def _slipped_since(sim, count: int) -> tuple[str, ...]:
    return tuple(dict.fromkeys(part for _t, part, _side in sim.slips[count:]))
