"""Re-grasp in a recovery: set a part down where it started, then carry it on as first planned.

A part that slipped, dropped or was let go off target lies where the physics left it: on its
side, at the table's edge, against a neighbour. The grasps written in the task (and the
planner's proposals that clear the scene both there and at the goal) were made for the part's
planned rest, and often none of them works from where it lies now. A person would put it down
in a better way first. :func:`with_regrasp` does the same with a general rule: one extra
``prepare`` move of the part from where it lies to its initial pose (free: the part left it,
the first plan picked it there, so its depart is known), and its next move then starts there
again, with the depart of the first plan. The part's grasps then only have to work at two
poses at a time (where it lies and its initial pose, in the open), not at where it lies and
its goal. Only a recovery uses this, after the plan from where the part lies failed.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pr2_assembly.model.geometry import pose_error
from pr2_assembly.model.plan_types import Step

UP = np.array([0.0, 0.0, 1.0])
REGRASP_REASON = "re-grasp: set down where it started, to be picked up as first planned"


def regrasp_needed(part: str, poses: dict, initial: np.ndarray, tolerances: tuple[float, float]) -> bool:
    """True when ``part`` lies off its initial pose by more than the run's tolerances."""
    position, rotation = pose_error(poses[part], initial)
    return position > tolerances[0] or rotation > tolerances[1]


def first_depart(first_steps, part: str, initial: np.ndarray) -> np.ndarray:
    """The depart of the first plan's move of ``part`` out of ``initial`` (e.g. up out of a
    rack's slot), else straight up."""
    for step in first_steps:
        if step.part == part and pose_error(step.start, initial)[0] < 1e-6:
            return np.asarray(step.depart, dtype=float)
    return UP.copy()


def with_regrasp(steps: list, part: str, lying: np.ndarray, initial: np.ndarray, depart) -> list:
    """``steps`` with a move of ``part`` from ``lying`` to ``initial`` before its first move,
    which then starts at ``initial`` and departs along ``depart`` (the way it goes back in,
    reversed, is the approach of the set-down)."""
    depart = np.asarray(depart, dtype=float)
    first = next(i for i, s in enumerate(steps) if s.part == part)
    set_down = Step(
        part=part,
        stage="prepare",
        start=lying,
        target=initial,
        depart=UP.copy(),
        approach=-depart,
        reason=REGRASP_REASON,
    )
    moved = dataclasses.replace(steps[first], start=initial, depart=depart)
    return [*steps[:first], set_down, moved, *steps[first + 1 :]]
