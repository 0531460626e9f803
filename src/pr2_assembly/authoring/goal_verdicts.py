"""The verdicts of one part's holds at its goal, for the placement search
(:func:`.assembly_placement._reaches_goals`): the reach model's (:meth:`.grasp_reach.ReachModel.
verdict`), then the held gripper's among the parts built before it (:mod:`.insert_clearance`),
up to the first hold that works; a goal no usual hold reaches tries the part's flush holds.
Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.grasp_holds import single_holds
from pr2_assembly.authoring.insert_clearance import insert_hit
from pr2_assembly.authoring.progress import current
from pr2_assembly.authoring.reach_checks import CHECK_INSERT, Verdict


def first_working(reach, name: str, holds, goal, obstruction, torsos, held=None, known=None) -> list:
    """The :class:`.grasp_reach.Verdict` of each of ``holds`` at ``goal``, up to the first that
    works; ``held`` (an :class:`.reach_checks.Obstruction`, or None): a hold the reach model
    passes must also keep its held gripper clear of it at the goal
    (:func:`.insert_clearance.insert_hit`).
    ``known`` (:class:`.placement_memo.HoldVerdicts`, or None): verdicts found before at this
    goal, with this obstruction and ``held``; those found here are added to it."""
    progress, verdicts = current(), []
    for k, hold in enumerate(holds):
        progress.beat(f"part {name}, hold {k + 1}/{len(holds)}")
        verdict = known.get(hold) if known is not None else None
        if verdict is None:
            verdict = _held_verdict(reach, hold, goal, obstruction, torsos, held)
            if known is not None:
                known.put(hold, verdict)
        verdicts.append(verdict)
        if verdict.works:
            break
    return verdicts


def _held_verdict(reach, hold, goal: np.ndarray, obstruction, torsos, held) -> Verdict:
    """The reach model's verdict of ``hold`` at ``goal``, then the held gripper's (``held``)."""
    verdict = reach.verdict(hold, goal, obstruction, torsos)
    hit = insert_hit(hold, goal, held) if held is not None and verdict.works else ""
    return Verdict(CHECK_INSERT, hit) if hit else verdict


def flush_verdicts(reach, part, goal, proposals: dict, obstruction, torsos, held=None, known=None) -> list:
    """Verdicts of the part's flush holds (:func:`.grasp_holds.flush_proposals`: the fingertips
    end at its far face) at a goal no usual hold reaches, up to the first that works; they are
    added to ``proposals[part.name]`` (asked once an orientation), so the report counts them
    (``held``, ``known``: as :func:`first_working`'s)."""
    key = (part.name, "flush")
    if key in proposals:  # added to the usual holds, which were just checked
        return []
    proposals[key] = single_holds(part, goal, None, None, flush=True)  # all: few, rarely asked
    proposals[part.name] = [*proposals[part.name], *proposals[key]]
    return first_working(reach, part.name, proposals[key], goal, obstruction, torsos, held, known)
