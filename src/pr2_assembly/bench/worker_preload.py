"""Imported by a sweep's process before it forks its local workers (:mod:`sweep`).

Importing this module loads what every bench run needs before its first step: the planners,
the simulator and their native libraries (numpy, trimesh, OMPL, FCL, ODE), the parsed PR2 model
and the arms' kinematics with their numba kernels (one IK solve a side loads the machine code
from numba's disk cache). Every worker forked afterwards starts with them in memory, so the
sweep pays for them once, as a serial sweep does, instead of once a worker. A Dask worker
imports it once a worker process with ``dask worker ... --preload pr2_assembly.bench.worker_preload``.
"""

from __future__ import annotations

import logging

import ode  # noqa: F401  (the simulator's native library, which the pipeline loads late)
import ompl.geometric  # noqa: F401

# the planners and the simulator: what a bench run imports
import pr2_assembly.pipeline
import pr2_assembly.simulation  # noqa: F401
from pr2_assembly.robot import robot_model
from pr2_assembly.robot.kinematics import ArmKinematics

_LOG = logging.getLogger(__name__)


def warm() -> None:
    """Parse the robot model and solve one IK a side (its FK pose at the joints' middle)."""
    robot_model.robot_urdf()
    for arm in (ArmKinematics("right"), ArmKinematics("left")):  # their chains are cached
        found = arm.ik(arm.fk(arm.mid))
        if not found.success:  # a warm-up only: a worker would load the kernels on its own
            _LOG.warning("worker warm-up: %s arm IK failed (%s)", arm.side, found.message)


warm()
