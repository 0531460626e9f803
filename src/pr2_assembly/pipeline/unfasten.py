"""Taking a fastened part off again: the replan's explicit ``unfasten`` plan step.

The simulator fixes a part released at its goal to its seated partners (``simulation.sim_fasten``:
the abstraction of the screws, dowels or glue the PR2 does not model). A recovery whose task
plan takes such a part off again (to park it while a knocked or slipped part is put back, and
then re-seat it) used to stop there. Now the part's first move in the replan gets an
``unfasten`` segment right after its ``grasp``: once the gripper holds it, the simulator (in
process, or the simulator node's ``~unfasten_part``) removes its fixed joints, and the carry
lifts it off. Physically: the hand holds the part while the fasteners are undone (screws turned
out, dowels pulled, a glued joint broken), so the part does not drop when they let go. When the
part is set down at its goal again and released, it is fastened anew as any seated part is.
A plan without a recovery has no such segment.
"""

from __future__ import annotations

import dataclasses

from pr2_assembly.arm_planning import MotionSegment

KIND = "unfasten"


def fastened_parts(steps, fastened_to) -> dict[str, tuple[str, ...]]:
    """``{part: partners}`` of each part of ``steps`` the simulator has fastened
    (``fastened_to``: part -> names, the backend's call), in the order of the steps."""
    found = {}
    for step in steps:
        if step.part not in found:
            partners = tuple(fastened_to(step.part))
            if partners:
                found[step.part] = partners
    return found


def with_unfasten(arms, steps, parts) -> object:
    """``arms`` (an ArmPlan of ``steps``) with an ``unfasten`` segment after the grasp of each
    ``parts`` member's first step (at the start of that motion when it has no grasp)."""
    motions, todo = list(arms.motions), set(parts)
    for index, step in enumerate(steps):
        if step.part not in todo or index >= len(motions):
            continue
        todo.discard(step.part)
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
