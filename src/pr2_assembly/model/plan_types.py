"""Result types passed between the three planning stages (ROS-free; poses are 4x4 world arrays).

Every planner returns an object with ``success``, ``message`` and ``error_code``
(:class:`pr2_assembly.model.errors.ErrorCode`) plus its data, in the shape of OMPL's ``solve()``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.model.errors import ErrorCode

STAGE_PREPARE = "prepare"
STAGE_BUILD = "build"


@dataclass(frozen=True, eq=False)
class Step:
    """One move of one part.

    start, target : (4, 4) world poses of the part before and after the move.
    depart : (3,) unit vector, world frame: the straight motion that lifts the part out of
        ``start`` (e.g. ``+z`` out of a rack slot).
    approach : (3,) unit vector, world frame: the straight final motion into ``target``
        (e.g. ``-z`` down into a hole, ``+x`` sliding a shelf in). It is the reverse of the
        removal direction found by disassembly.
    """

    part: str
    stage: str
    start: np.ndarray
    target: np.ndarray
    depart: np.ndarray
    approach: np.ndarray
    reason: str = ""


@dataclass(frozen=True, eq=False)
class TaskPlan:
    """Ordered steps of a task, or a failure naming the blocking parts."""

    success: bool
    message: str
    error_code: ErrorCode
    steps: tuple[Step, ...] = ()
    method: str = "verified"
    heuristic_feasible: bool | None = None
    notes: tuple[str, ...] = ()
    planning_time_s: float = 0.0


@dataclass(frozen=True, eq=False)
class PartPath:
    """A collision-free path of one part: ``poses`` (N, 4, 4) world, N >= 2.

    ``phases`` labels each waypoint ``"depart"``, ``"transfer"`` or ``"insert"``.
    Lengths in m, rotations in rad; ``straight_*`` are the straight-line lower bounds.
    """

    part: str
    poses: np.ndarray
    phases: tuple[str, ...]
    length_m: float
    rotation_rad: float
    straight_length_m: float
    straight_rotation_rad: float
    planner: str = "RRTConnect"
    planning_time_s: float = 0.0
    clearance: float = float("nan")  # least distance (task units) of the part to its world on the path
    margin: float = float("nan")  # clearance margin (task units) the transfer was planned with


@dataclass(frozen=True, eq=False)
class ObjectPlan:
    """Paths for the steps of a task plan, in the same order."""

    success: bool
    message: str
    error_code: ErrorCode
    paths: tuple[PartPath, ...] = ()
    failed_part: str = ""
    planning_time_s: float = 0.0
    stats: dict = field(default_factory=dict)
