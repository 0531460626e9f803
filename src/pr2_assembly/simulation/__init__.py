"""The simulator (no ROS): an ODE world standing in for Gazebo.

Entry: :class:`Simulation` ``(task, SimSettings)``: the PR2 from the URDF (:mod:`.sim_robot`),
parts and obstacles (:mod:`.sim_parts`), friction-limited grasps (:mod:`.sim_grasp`), joint
trajectories validated before anything moves and played as a controller would
(:mod:`.sim_trajectory`, :func:`check_trajectory`; :func:`check_for` adds the simulator's limits
on duration and points, sampled 1,000 steps at a time); ``evaluate`` reports each part's final error.
:func:`rest_drift` (:mod:`.rest_check`): how far a part laid alone on a scene moves.
:class:`FaultInjector` (:mod:`.faults`) injects faults on purpose (slip, drop, push, offset).
"""

from pr2_assembly.simulation.faults import Fault, FaultInjector, FaultSchedule, parse_faults
from pr2_assembly.simulation.rest_check import rest_drift
from pr2_assembly.simulation.sim_robot import ARM_GAINS
from pr2_assembly.simulation.sim_trajectory import (
    ExecutionResult,
    check_for,
    check_point_count,
    check_trajectory,
)
from pr2_assembly.simulation.simulation import PartResult, SimSettings, Simulation

__all__ = [
    "ARM_GAINS",
    "ExecutionResult",
    "Fault",
    "FaultInjector",
    "FaultSchedule",
    "PartResult",
    "SimSettings",
    "Simulation",
    "check_for",
    "check_point_count",
    "check_trajectory",
    "parse_faults",
    "rest_drift",
]
