"""The grasp choice: which grasps (one arm, two, or a two-handed squeeze) the arm planner tries
for a part, in trial order, and which of them cannot hold it (:func:`candidates`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pr2_assembly.arm_planning.grasp_load import one_arm_can_hold, pair_can_hold
from pr2_assembly.arm_planning.grasps import PAIR_PREFIX
from pr2_assembly.arm_planning.squeeze import squeeze_grasps
from pr2_assembly.model.frames import ARMS
from pr2_assembly.model.geometry import invert
from pr2_assembly.model.ordering import quantised

MAX_AUTO_PAIRS = 4


@dataclass(frozen=True, eq=False)
class Candidate:
    """Side -> grasp for one (``{"right": g}``) or two arms (right first)."""

    grasps: dict

    @property
    def sides(self) -> tuple[str, ...]:
        return tuple(s for s in ARMS if s in self.grasps)

    @property
    def label(self) -> str:
        return "+".join(f"{s}/{self.grasps[s].name}" for s in self.sides)


def _preferred_sides(task, part_pose: np.ndarray) -> tuple[str, str]:
    y = quantised((invert(task.robot.base_pose) @ part_pose)[1, 3])  # a part on the middle: left first
    return ("right", "left") if y < 0 else ("left", "right")


def candidates(task, part, grasps, dense: np.ndarray) -> tuple[list[Candidate], list[str]]:
    """Candidates in trial order, and notes on grasps (and automatic pairs) that do not hold.

    Proposals made for pairs (``pair_<k>``, not listed in the task) are not tried alone. The
    part's two-handed squeezes come last, with every grasp set (the arm planner plans them by
    :mod:`.squeeze_step`; the object and base planners carry them as two-arm choices).
    """
    orientations = dense[:, :3, :3]
    singles, notes = [], []
    for side in _preferred_sides(task, dense[0]):
        for grasp in grasps:
            if grasp.arm not in (side, "any") or _pair_only(part, grasp):
                continue
            if one_arm_can_hold(part, grasp, orientations):
                singles.append(Candidate({side: grasp}))
            elif grasp.name not in notes:
                notes.append(grasp.name)
    by_name = {g.name: g for g in grasps}
    pairs = [
        Candidate({"right": by_name[right], "left": by_name[left]})
        for right, left in part.grasp_pairs
        if right in by_name and left in by_name
    ]
    if not pairs:
        auto = _auto_pairs(grasps, dense[0])
        pairs = [c for c in auto if pair_can_hold(part, c.grasps, orientations)]
        notes += [f"pair {c.label}" for c in auto if c not in pairs]
    squeezes = [Candidate(squeeze_grasps(hold)) for hold in part.squeezes]  # closed, pressing
    return singles + pairs + squeezes, notes


def _pair_only(part, grasp) -> bool:
    return grasp.name.startswith(f"{PAIR_PREFIX}_") and grasp not in part.grasps


def _auto_pairs(grasps, part_pose: np.ndarray) -> list[Candidate]:
    """Two-arm pairs from single grasps: the right hand on the right, tool points >= 15 cm apart;
    both hands from the same side first (along one edge of a panel), then the widest."""
    pairs = []
    for a in grasps:
        for b in grasps:
            ta, tb = part_pose @ a.tool_in_part, part_pose @ b.tool_in_part
            if a is b or a.arm == "left" or b.arm == "right" or quantised(ta[1, 3]) >= quantised(tb[1, 3]):
                continue
            span = quantised(np.linalg.norm(ta[:3, 3] - tb[:3, 3]))
            if span >= quantised(0.15):
                pairs.append((ta[:3, 0] @ tb[:3, 0] < 0.9, -span, Candidate({"right": a, "left": b})))
    pairs.sort(key=lambda item: item[:2])
    return [c for *_key, c in pairs[:MAX_AUTO_PAIRS]]
