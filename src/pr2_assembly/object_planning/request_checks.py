"""Checks of an object-planning request and of a step's end poses (before any search).

A request that cannot be planned at all raises :class:`RequestError`; a step whose poses lie
outside the workspace or in collision raises :class:`StepError` (an expected failure).
"""

from __future__ import annotations

import math

import numpy as np

from pr2_assembly.model import Task
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.geometry import is_finite_pose
from pr2_assembly.model.plan_types import Step
from pr2_assembly.object_planning.object_lines import StepError, unit
from pr2_assembly.object_planning.part_probe import StepProbes
from pr2_assembly.object_planning.scale import Lengths
from pr2_assembly.object_planning.se3_planning import check_planner


def check_inside(task: Task, poses: dict) -> None:
    lower, upper = task.workspace
    for what, pose in poses.items():
        position = pose[:3, 3]
        if np.any(position < lower - 1e-9) or np.any(position > upper + 1e-9):
            reason = f"{what} {np.round(position, 3).tolist()} is outside the workspace"
            raise StepError(ErrorCode.OUT_OF_BOUNDS, reason)


def check_endpoints(probes: StepProbes, step: Step) -> None:
    """Raise StepError when the start or target is in collision; each is measured along the
    straight line that leaves it (depart) or enters it (approach), as the lines are."""
    ends = (
        (step.start, "start", ErrorCode.START_IN_COLLISION, step.depart),
        (step.target, "target", ErrorCode.GOAL_IN_COLLISION, step.approach),
    )
    for pose, what, code, along in ends:
        if not probes.contact.free(pose, along=unit(along)):
            blockers = probes.blockers(pose, probes.contact.padding)
            raise StepError(code, f"{what} pose is in collision with {blockers}")


def check_settings(planner: str, time_budget_s: float, clearance_m: float | None, lengths: Lengths) -> float:
    """The clearance to use (``None``: the task's); raises RequestError for unusable settings."""
    check_planner(planner)
    if not (math.isfinite(time_budget_s) and time_budget_s > 0.0):
        raise RequestError(f"time_budget_s must be a positive number of seconds, got {time_budget_s!r}")
    if clearance_m is None:
        return lengths.clearance
    if not (0.0 <= clearance_m <= lengths.max_clearance):
        raise RequestError(f"clearance_m must be in [0, {lengths.max_clearance:g}] m, got {clearance_m!r}")
    return float(clearance_m)


def check_step(task: Task, step: Step) -> None:
    """Raise :class:`RequestError` for a step that cannot be planned at all."""
    if step.part not in {p.name for p in task.parts}:
        raise RequestError(f"step moves {step.part!r}, which is not a part of task {task.name}")
    for what in ("start", "target"):
        if not is_finite_pose(np.asarray(getattr(step, what), dtype=float)):
            raise RequestError(f"step {step.part}: {what} is not a finite rigid 4x4 pose")
    for what in ("depart", "approach"):
        vector = np.asarray(getattr(step, what), dtype=float)
        if vector.shape != (3,) or not np.all(np.isfinite(vector)) or np.linalg.norm(vector) < 1e-9:
            raise RequestError(f"step {step.part}: {what} must be a finite non-zero 3-vector")
