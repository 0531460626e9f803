"""Why a goal is out of reach: the failed check of each hold at the best placement, one line.

make_task tries placements of the assembly until every part's goal has a hold that works
(:meth:`.grasp_reach.ReachModel.verdict`: IK at the grasp, IK at the pre-grasp, the open
gripper's clearance, a pair's grippers apart). When none does, the error names the placement
where the search got furthest (most parts reached, then the failing part's hold that passed the
most checks), counts which check failed for that part's holds there, names the best hold's
failure (the arm, what its gripper hits), and says whether another torso height would reach
(the base planner's heights; the fixed base keeps the scene's).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.arm_planning import MAX_PROPOSAL_WIDTH_M
from pr2_assembly.authoring.reach_checks import CHECK_IK, CHECK_INSERT, CHECK_PRE_GRASP, CHECKS, Obstruction
from pr2_assembly.authoring.task_layout import candidate_positions
from pr2_assembly.base_planning import TORSO_HEIGHTS_M

PICKS_COUNTED = 40  # free resting places whose holds a layout error accounts for
JAWS = f"jaws at most {MAX_PROPOSAL_WIDTH_M * 100:.1f} cm apart"  # why a thick part has few


@dataclass
class Miss:
    """One placement where a part's goal had no working hold."""

    yaw: float  # rad
    xy: tuple  # assembly centre (m)
    goals: dict  # name -> (4, 4)
    part: str
    reached: int  # parts reached before it
    verdicts: list  # Verdict of each hold, in the holds' order
    holds: list = field(default_factory=list)  # the part's holds there

    @property
    def score(self) -> tuple[int, int]:
        return self.reached, max((v.depth for v in self.verdicts), default=-1)


def best_miss(best: Miss | None, miss: Miss) -> Miss:
    """The better of two misses (the earlier on a tie: nearer the middle of reach)."""
    return miss if best is None or miss.score > best.score else best


def hold_label(hold) -> str:
    """``"right auto_3"`` or ``"right pair_1 + left pair_4"``."""
    return " + ".join(f"{side} {grasp.name}" for side, grasp in hold.grasps)


def describe(miss: Miss, holds, torso_line: str, proposals: int | None = None) -> str:
    """The one-line account of ``miss`` (``holds``: the part's holds, as ``miss.verdicts``;
    ``proposals``: how many grasps the part's surface offers the gripper, when known)."""
    where = f"yaw {np.degrees(miss.yaw):.0f} deg, x {miss.xy[0]:.2f} y {miss.xy[1]:.2f} m"
    plural = "" if proposals == 1 else "s"
    offered = "" if proposals is None else f" (of its {proposals} grasp proposal{plural}, {JAWS})"
    if not holds:
        return f"at the best placement ({where}) part {miss.part} has no grasp that holds it{offered}"
    counts = Counter(v.check for v in miss.verdicts)
    failed = ", ".join(f"{check} {counts[check]}" for check in CHECKS if counts[check])
    k = max(range(len(holds)), key=lambda i: (miss.verdicts[i].depth, -i))
    return (
        f"at the best placement ({where}) part {miss.part}'s {len(holds)} grasp/arm choices{offered} fail: "
        f"{failed} (best {hold_label(holds[k])}: {miss.verdicts[k]}); {torso_line}"
    )


def torso_line(reach, holds, verdicts, pose: np.ndarray) -> str:
    """Whether holds that fail an IK check would pass both at another torso height."""
    failing = [h for h, v in zip(holds, verdicts) if v.check in (CHECK_IK, CHECK_PRE_GRASP)]
    if reach.torso_height is None:
        return _stations_line(reach, failing, pose)
    heights: Counter = Counter()
    for hold in failing:
        heights.update(reach.torso_heights_reaching(hold, pose))
    scene = f"the scene's {reach.torso_height:.2f} m"
    if not failing:
        return f"torso height: the IK passes at {scene}"
    if not heights:
        return f"torso height: no torso height reaches the {len(failing)} failing IK ({scene})"
    best = max(heights, key=lambda h: (heights[h], -h))
    return f"torso height: {heights[best]} of {len(failing)} failing IK reach at torso {best:.2f} m ({scene})"


def _stations_line(reach, failing, pose: np.ndarray) -> str:
    """For a robot that drives: its stations' torso heights, all of which a failing IK missed
    (the verdict takes the best of every station)."""
    stations = reach.torsos(pose)
    where = f"{len(stations)} stations at torso {min(TORSO_HEIGHTS_M):.2f} to {max(TORSO_HEIGHTS_M):.2f} m"
    if not failing:
        return f"torso height: the IK passes from one of the {where}"
    return f"torso height: none of the {where} reaches the {len(failing)} failing IK"


def summary_of(miss: Miss, reach, obstruction, proposals: int | None = None) -> str:
    """:func:`describe` with the verdicts recomputed naming what each gripper hits
    (``proposals``: the part's grasp proposals, counted); a hold that failed only its held
    gripper along the insertion (:mod:`.insert_clearance`) keeps that verdict."""
    pose, holds = miss.goals[miss.part], miss.holds
    verdicts = [reach.verdict(h, pose, obstruction) for h in holds]
    held = {k for k, v in enumerate(miss.verdicts) if v.check == CHECK_INSERT}
    verdicts = [miss.verdicts[k] if v.works and k in held else v for k, v in enumerate(verdicts)]
    named = Miss(miss.yaw, miss.xy, miss.goals, miss.part, miss.reached, verdicts, holds)
    return describe(named, holds, torso_line(reach, holds, verdicts, pose), proposals)


def pick_account(options, layout, reach, names) -> str:
    """Why the first :data:`PICKS_COUNTED` free places of the part's rests (``options`` of
    :func:`.task_layout.pick_options`, front row first) take no hold: the failed checks counted,
    and the best hold's failure (``names``: of ``layout.resting``, for what a gripper hits).
    Every surface of the layout is walked (:func:`free_picks`): with the work surface full, the
    places on another one are the account, not "no free place"."""
    obstruction = Obstruction.of(layout.resting, names)
    counts: Counter = Counter()
    best, tried = None, 0
    for pick, holds in free_picks(options, layout, PICKS_COUNTED):
        tried += 1
        for hold in holds:
            verdict = reach.verdict(hold, pick, obstruction)
            counts[verdict.check or "works at the pick but not along the carry"] += 1
            if best is None or verdict.depth > best[0].depth:
                best = (verdict, hold)
    if not tried:
        on = " or ".join(s.name for s in layout.surfaces)
        return f"no free place on {on} fits any of its resting poses"
    failed = ", ".join(f"{check} {n}" for check, n in sorted(counts.items(), key=lambda c: -c[1]))
    return (
        f"at the first {tried} free places of its resting poses, {sum(counts.values())} grasp/arm "
        f"choices: {failed} (best {hold_label(best[1])}: {best[0] or 'works at the pick'})"
    )


def free_picks(options, layout, count: int) -> list:
    """``(pick (4, 4), holds)`` of the first ``count`` free places of ``options``' rests, each
    surface of the layout in turn (front row first: :func:`.task_layout.candidate_positions`),
    a rest on a further surface raised or lowered to its top (the options lie on the first)."""
    found = []
    for surface in layout.surfaces:
        for xy in candidate_positions(surface, np.random.default_rng(0)):
            for pose, lo, hi, holds, _ in options:
                if len(found) == count:
                    return found
                if not layout.free(lo + xy, hi + xy):
                    continue
                pick = pose.copy()
                pick[:2, 3] += xy
                pick[2, 3] += surface.z - layout.surface.z
                found.append((pick, holds))
    return found


def placements_tried(grid: dict, fine: dict, around_m: float) -> str:
    """How many placements were tried (``grid``: part -> grid points where it was missed first;
    ``fine``: the same at the points within ``around_m`` of the best, empty when none were
    tried), and which part was missed first how often when more than one was: the error names
    the best placement's part, whose account follows, not the part missed most often (the
    cabinet's left door, missed first at most placements, was reached where its top was missed)."""
    tried = f"{sum(grid.values())} placements tried"
    if fine:
        tried += f", and {sum(fine.values())} within {around_m * 1000:.0f} mm of the best"
    misses = {name: grid.get(name, 0) + fine.get(name, 0) for name in {*grid, *fine}}
    if len(misses) == 1:
        return tried
    counts = sorted(misses.items(), key=lambda item: (-item[1], item[0]))
    return tried + "; missed first: " + ", ".join(f"{name} at {n}" for name, n in counts)


__all__ = [
    "Miss",
    "best_miss",
    "describe",
    "hold_label",
    "pick_account",
    "placements_tried",
    "summary_of",
    "torso_line",
]
