"""Which not-yet-built parts lie *in* a part's goal, measured on their pieces (the task planner's
preparing stage parks them first).

The way-in sweep of :func:`.sweeps.sweep_hits` lets a contact stand that the motion does not
deepen, so a tilted piece lying in a goal (a block that fell into the slot of one a push knocked
out) was no blocker there. Units: m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.task_planning.boxes import Boxes
from pr2_assembly.task_planning.sweeps import piece_depth

OCCUPY_DEPTH_M = 0.005  # a piece this deep in a goal lies in it (contacts: < 1 mm)


def is_off(pose: np.ndarray, goal: np.ndarray) -> bool:
    """``pose`` (4, 4) is not exactly ``goal``."""
    return bool(np.abs(pose - goal).max() > 1e-6)


def occupants(goal: Boxes, pending: Boxes, skip=()) -> set:
    """Owners of ``pending`` (but ``skip``: parts at their own goal, which a goal only touches)
    whose pieces sink deeper than ``OCCUPY_DEPTH_M`` into ``goal``.

    The sweep lets a contact stand that the motion does not deepen, so a tilted piece lying
    *in* the goal (a block that fell into the slot of one knocked out) was not a blocker. Only
    pieces whose boxes overlap by that much along every axis are measured (FCL is slow)."""
    overlap = np.minimum(pending.hi[None], goal.hi[:, None]) - np.maximum(pending.lo[None], goal.lo[:, None])
    deep = np.all(overlap > OCCUPY_DEPTH_M, axis=2) & ~np.isin(pending.owner, list(skip))[None, :]
    found = set()
    for i, j in zip(*np.nonzero(deep & ~(goal.aligned[:, None] & pending.aligned[None, :]))):
        if pending.owner[j] not in found and piece_depth(*goal.items[i], *pending.items[j]) > OCCUPY_DEPTH_M:
            found.add(pending.owner[j])
    return found
