"""Base/torso trajectories in the simulator: the kinematic mount follows them, the arms hold.

See :mod:`sim_base` for the mount and the request format. Units: m, rad, s.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.simulation import sim_base
from pr2_assembly.simulation.sim_trajectory import ExecutionResult

RECORD_S = 0.01
"""Period (s) of the base poses recorded during a base trajectory."""


def execute(sim, trajectory):
    """Run a base/torso trajectory on ``sim`` (a :class:`Simulation`), the arms holding their targets.

    ``trajectory`` has ``joint_names``, ``times`` (N,) and ``positions`` (N, J). Returns the
    :class:`ExecutionResult` (arm tracking errors, slips of held parts) and the recorded
    ``(x, y, yaw)`` base poses (M, 3), one every :data:`RECORD_S`.
    """
    mount = sim.robot.mount
    plan = sim_base.check_request(trajectory.joint_names, trajectory.times, trajectory.positions, mount)
    with sim.arm_sleep.driving(sim.robot.arms):  # the arms ride on the mount through their hinges
        return _drive(sim, mount, plan)


def _drive(sim, mount, plan):
    dt, zero = sim.settings.step_s, np.zeros(14)
    count, every = int(np.ceil(plan.times[-1] / dt - 1e-9)), max(1, round(RECORD_S / dt))
    slips_before, worst, track = len(sim.slips), 0.0, [mount.planar()]
    for k in range(1, count + 1):
        target = plan.at(k * dt)
        mount.aim(target[:3], target[3], dt)
        sim.robot.drive(sim.robot.hold, zero)
        sim.physics_step()
        worst = max(worst, float(np.abs(sim.robot.hold - sim.robot.q).max()))
        if k % every == 0 or k == count:
            track.append(mount.planar())
    mount.stop()
    slipped = tuple(sorted({part for _, part, _ in sim.slips[slips_before:]}))
    final = float(np.abs(sim.robot.hold - sim.robot.q).max())
    message = "executed" if not slipped else f"slipped: {', '.join(slipped)}"
    code = ErrorCode.SUCCESS if not slipped else ErrorCode.SLIPPED
    result = ExecutionResult(not slipped, message, code, worst, final, count * dt, slipped)
    return result, np.array(track)
