"""Taking a fastened part off again: the replan's explicit ``unfasten`` plan step.

The simulator fixes a part released at its goal to its seated partners (``simulation.sim_fasten``:
the abstraction of the screws, dowels or glue the PR2 does not model). A recovery whose task
plan takes such a part off again (to park it while a knocked or slipped part is put back, and
then re-seat it) used to stop there. Now every move of the replan whose part is fastened when
the move starts gets an ``unfasten`` segment right after its ``grasp``: once the gripper holds
it, the simulator (in process, or the simulator node's ``~unfasten_part``) removes its fixed
joints, and the carry lifts it off. Physically: the hand holds the part while the fasteners are
undone (screws turned out, dowels pulled, a glued joint broken), so the part does not drop when
they let go. When the part is set down at its goal again and released, it is fastened anew as
any seated part is, so a later move of it (or of a partner it was fastened to then) in the same
plan is undone again (:func:`fastened_moves` follows the fastenings through the steps). A plan
without a recovery has no such segment.
"""

from __future__ import annotations

import dataclasses

from pr2_assembly.arm_planning import MotionSegment
from pr2_assembly.model.fastening import fastened_partners, seated_pair

KIND = "unfasten"


def fastened_moves(steps, fastened_to, task, poses: dict) -> list[tuple[str, ...]]:
    """For each step of ``steps``, the parts its part is fastened to when its move starts
    (sorted; () when none): at first those the simulator has (``fastened_to``: part -> names,
    the backend's call), then as the steps before undo them and, setting a part down at its
    goal, fasten it again to the partners of ``task`` (:func:`.fastening.fastened_partners`)
    seated as the simulator judges it (:func:`.fastening.seated_pair`), the parts at ``poses`` (4x4,
    world) until they move."""
    partners, joined, where = None, {}, dict(poses)
    goals = {p.name: p.goal for p in task.parts}

    def now(part: str) -> set:
        if part not in joined:
            joined[part] = set(fastened_to(part))
        return joined[part]

    moves = []
    for step in steps:
        undone = now(step.part)
        moves.append(tuple(sorted(undone)))
        for other in undone:
            now(other).discard(step.part)
        undone.clear()
        # any step's part left seated is fastened, as the simulator fastens whenever a hand
        # opens on a seated part or a push ends, whatever the step's stage
        where[step.part] = step.target
        partners = fastened_partners(task) if partners is None else partners
        for other in partners.get(step.part, ()):
            if other in where and seated_pair(where[step.part], goals[step.part], where[other], goals[other]):
                now(step.part).add(other)
                now(other).add(step.part)
    return moves


def undone_parts(steps, moves) -> dict[str, tuple[str, ...]]:
    """``{part: partners}`` of the moves that unfasten (``moves`` as :func:`fastened_moves`),
    the partners of each part's moves together, in the order of the steps."""
    found = {}
    for step, partners in zip(steps, moves):
        if partners:
            found[step.part] = tuple(sorted({*found.get(step.part, ()), *partners}))
    return found


def with_unfasten(arms, moves) -> object:
    """``arms`` (an ArmPlan) with an ``unfasten`` segment after the grasp of each motion whose
    entry of ``moves`` (:func:`fastened_moves` of its steps) names partners (at the start of
    that motion when it has no grasp)."""
    motions = list(arms.motions)
    for index, partners in enumerate(moves[: len(motions)]):
        if partners:
            motions[index] = _unfastening(motions[index])
    return dataclasses.replace(arms, motions=tuple(motions))


def _unfastening(motion):
    segments = list(motion.segments)
    kinds = [s.kind for s in segments]
    at = kinds.index("grasp") + 1 if "grasp" in kinds else 0
    arms = segments[at - 1].arms if at else motion.arms
    segments.insert(at, MotionSegment(kind=KIND, arms=tuple(arms), trajectory=None))
    return dataclasses.replace(motion, segments=tuple(segments))


def describe(parts: dict) -> str:
    """``seat from frame_left, frame_right; ...`` for the log."""
    return "; ".join(f"{part} from {', '.join(partners)}" for part, partners in parts.items())
