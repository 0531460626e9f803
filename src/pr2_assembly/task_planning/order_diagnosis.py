"""Why a goal assembly has no removal order, in one line: the pair, the direction, the depth.

Used by ``make_task`` (which must never write a task that task planning rejects) to say what in
the model blocks: the part whose best removal direction is blocked by the fewest bodies, that
direction, the first blocker, and the contact depth of the pair measured the way the removal sweeps
measure it (:func:`.sweeps.piece_depth`: GJK/EPA on solid pieces, the loader's triangle depth on
raw triangles) at the goal and where the move first deepens it past the allowed depth; a screwed
pair along its thread's axis without the thread's pieces, as the sweeps judge it (:mod:`.thread_sweep`).
When a part is free to leave but a standing rule refuses it (the parts left would topple or
stand on a knife edge, :mod:`.standing`, or putting it on last rocks them over, :mod:`.rocking`),
the line names those parts, their way out and the rule's reason instead of a blocked pair.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.task_planning.disassembly import ROCKED_WHY, TOPPLED_WHY, AssemblyModel, clear_distance
from pr2_assembly.task_planning.sweeps import FCL_STEP_M, travel_depth
from pr2_assembly.task_planning.thread_sweep import ScrewedBody


def direction_name(vector) -> str:
    """``+z``, ``-x`` for an axis, else the rounded vector."""
    vector = np.asarray(vector, float)
    axis = int(np.argmax(np.abs(vector)))
    if abs(vector[axis]) > 0.999:
        return ("+" if vector[axis] > 0 else "-") + "xyz"[axis]
    return str(np.round(vector, 2).tolist())


def first_deepening(model: AssemblyModel, name: str, other: str, direction) -> tuple[float, float, float]:
    """``(travel, start depth, depth)`` (m) where moving ``name`` along ``direction`` first takes
    one of its pieces deeper into body ``other`` than the allowed depth past its start depth
    (the sweeps' measure, :func:`.sweeps.deepens`); ``(nan, 0, 0)`` when it never does."""
    allowance = model.task.contacts.allowed_depth(name, other)
    body = [item for item, owner in zip(model.goal_all.items, model.goal_all.owner) if owner == other]
    moving = model.goal[name]
    direction = np.asarray(direction, float)
    lo, hi = moving.bounds()
    distance = clear_distance(lo, hi, model.bounds, direction)
    sweep = model.thread_sweeps(model.task.part(name), direction).get(other)
    screws = [ScrewedBody(sweep, item, body) if sweep else None for item in moving.items]
    starts = [travel_depth(item, body, direction, 0.0, screw) for item, screw in zip(moving.items, screws)]
    for t in np.arange(1, int(2 * distance / FCL_STEP_M) + 2) * FCL_STEP_M / 2:  # half steps, all the way
        for item, start, screw in zip(moving.items, starts, screws):
            depth = travel_depth(item, body, direction, float(t), screw)
            if depth > start + allowance:
                return float(t), start, depth
    return float("nan"), 0.0, 0.0


def explain_no_order(task, stuck=None) -> str:
    """One line naming the most nearly free part of ``stuck`` (default every part), its best
    direction, the blocker along it and their measured depths; or, when parts of ``stuck`` are
    free to leave but refused by a standing or rocking rule, each of them with that rule's reason."""
    model = AssemblyModel(task).build()
    names = sorted(stuck or model.directions)
    everyone = set(model.directions)
    standing = _standing_refusals(model, names)
    if standing:
        return standing
    best = None
    for name in names:
        for k, direction in enumerate(model.directions[name]):
            blockers = sorted(
                (model.block_parts[name][k] & (everyone - {name})) | model.block_obstacles[name][k]
            )
            if blockers and (best is None or len(blockers) < len(best[2])):
                best = (name, direction, blockers)
    if best is None:
        return "every part leaves along some direction; the order fails on support (see the planner)"
    name, direction, blockers = best
    travel, start, depth = first_deepening(model, name, blockers[0], direction)
    allowed = task.contacts.allowed_depth(name, blockers[0])
    if np.isnan(travel):  # the convex sweep blocks, the pieces' depth never grows past its allowance
        return (
            f"{name} and {blockers[0]}: along {direction_name(direction)} (its freest direction) the "
            f"sweep is blocked but the contact never deepens past the allowed {allowed * 1000:.2f} mm "
            f"(blocked by {', '.join(blockers)})"
        )
    return (
        f"{name} and {blockers[0]}: along {direction_name(direction)} (its freest direction) the contact "
        f"deepens from {start * 1000:.2f} to {depth * 1000:.2f} mm after {travel * 1000:.0f} mm "
        f"(allowed {allowed * 1000:.2f} mm more; blocked by {', '.join(blockers)})"
    )


STANDING_WHY = (TOPPLED_WHY, ROCKED_WHY)  # how disassembly's standing refusals begin


def _standing_refusals(model: AssemblyModel, names) -> str:
    """'' unless a part of ``names`` (the parts the search was left with) is free to leave them
    but refused by a standing rule (the rest would not stand, or putting it on last rocks
    them over): then those parts, their way out and the rule's reason, joined in one line.
    The blocked pair would hide what actually refuses the free parts."""
    state = frozenset(names)
    out = []
    for name in names:
        k = model.free_direction(name, state - {name})
        why = model.removal(name, state)[1] if k is not None else ""
        if why.startswith(STANDING_WHY):
            out.append(f"{name} leaves along {direction_name(model.directions[name][k])} but {why}")
    return "; ".join(out)
