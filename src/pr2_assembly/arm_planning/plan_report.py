"""What an arm plan says about itself: the most advanced failure of a step, the call's spent
budget, and the summary of the motions planned (message and log table)."""

from __future__ import annotations

import dataclasses
import logging

from pr2_assembly.arm_planning.arm_types import Failure
from pr2_assembly.model.errors import ErrorCode

_LOG = logging.getLogger(__name__)


def best_failure(failures: list[Failure], unholdable: list[str], rejected: str = "") -> Failure:
    """The step's failure that got furthest (phase, then path waypoint), its reason naming how
    many choices failed and the grasps no arm can hold; NO_GRASP when nothing was tried."""
    singles = [n for n in unholdable if not n.startswith("pair ")]
    pairs = [n.removeprefix("pair ") for n in unholdable if n.startswith("pair ")]
    note = f"; one arm cannot hold grasp(s) {', '.join(singles)}" if singles else ""
    note += f"; two arms cannot hold pair(s) {', '.join(pairs)}" if pairs else ""
    note += rejected
    if not failures:
        return Failure(ErrorCode.NO_GRASP, f"no usable grasp{note}", "grasp", -1)
    rank = {"move": 0, "grasp": 0, "approach": 1, "carry": 2, "retreat": 3}
    best = max(failures, key=lambda f: (rank.get(f.phase, 0), f.waypoint))
    reason = (
        f"{len(failures)} grasp/arm choice(s) failed; best {best.label} failed in {best.phase}"
        f" at path waypoint {best.waypoint}: {best.reason}{note}"
    )
    return dataclasses.replace(best, reason=reason)


def time_spent(budget: float) -> Failure:
    """The failure of a step not started: the call's ``budget`` (work seconds) was spent."""
    message = f"the call's time budget of {budget:.0f} s was spent"
    return Failure(ErrorCode.TIMEOUT, message, "budget", 0)


def motion_text(motions) -> str:
    """``"58.9 s of motion (48.9 s of arm trajectories, 10 gripper actions)"``: the arms' share is
    what a simulator runs as trajectories; a gripper action counts its planned time."""
    segments = [seg for m in motions for seg in m.segments]
    arm_s = sum(seg.duration_s for seg in segments if seg.trajectory is not None)
    grips = sum(1 for seg in segments if seg.trajectory is None)
    total_s = sum(m.duration_s for m in motions)
    return f"{total_s:.1f} s of motion ({arm_s:.1f} s of arm trajectories, {grips} gripper actions)"


def log_summary(motions) -> None:
    _LOG.info("%-16s %-11s %-26s %9s %9s", "part", "arms", "grasps", "motion s", "planned s")
    for m in motions:
        _LOG.info("%-16s %-11s %-26s %9.1f %9.2f", m.part, "+".join(m.arms), "+".join(m.grasp_names),
                  m.duration_s, m.planning_time_s)  # fmt: skip
