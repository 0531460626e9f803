"""make_task's last check: task planning orders the task it is about to write, or nothing is written.

make_task plans the assembly at its goal in memory (:func:`order_task`) before the slow layout,
and the written task, loaded from a staging folder, before moving it into place. A model without an order is a
one-line :class:`NoOrderError` naming the pair, the direction tried and the measured depth
(:func:`pr2_assembly.task_planning.explain_no_order`).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

from pr2_assembly.authoring.progress import capped
from pr2_assembly.model import Task
from pr2_assembly.model.connections import Contacts
from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.model.solids import solid_pieces
from pr2_assembly.task_planning import PlanTimeoutError, explain_no_order, plan, removal_directions

# task planning's own budget is 10 s; the meshes are decomposed before it. Inside a make_task
# its work also counts in the make_task's limit, checked after the call (:func:`.progress.capped`)
ORDER_BUDGET_S = 30.0


class NoOrderError(AssemblyError):
    """The model has no assembly order (the message names the pair, direction and depth)."""

    code = ErrorCode.NO_ORDER
    task_name = ""  # the task not ordered ("": a message of its own, e.g. several orientations')
    reason = ""  # why, without the leading "no assembly order for TASK: "

    @classmethod
    def of_task(cls, task_name: str, reason: str) -> NoOrderError:
        """``no assembly order for TASK_NAME: REASON``, its two parts kept as attributes."""
        error = cls(f"no assembly order for {task_name}: {reason}")
        error.task_name, error.reason = task_name, " ".join(reason.split())
        return error


def order_task(
    scene,
    parts: dict,
    goals: dict,
    initials: dict,
    kept,
    root: Path,
    tolerance: float,
    overlaps,
    connections=(),
) -> Task:
    """A task of ``parts`` (name -> Part) at ``goals``, starting at ``initials`` (name -> 4x4; a
    part left out starts at its goal), with the scene's robot and the obstacles ``kept``;
    ``fasten: contact``, ``overlaps`` ``[a, b, depth]`` and ``connections`` (screws) as make_task
    writes them."""
    posed = [replace(p, initial=initials.get(n, goals[n]), goal=goals[n]) for n, p in parts.items()]
    contacts = Contacts(tolerance, tuple(tuple(o) for o in overlaps), tuple(connections), "contact")
    return Task(
        Path(root).name,
        Path(root),
        tuple(posed),
        tuple(kept),
        scene.parking_lot,
        scene.robot,
        scene.workspace,
        contacts=contacts,
        surfaces=scene.surfaces,
    )


def check_order(task: Task, time_budget_s: float | None = None) -> None:
    """Raise :class:`NoOrderError` unless task planning orders ``task`` (another failure of the
    planner, such as its time budget, raises :class:`AssemblyError` with the planner's code).

    The meshes are decomposed first, outside the budget (remembered by content, so the planner
    finds them done): a cold CoACD cache took more than the budget on its own for a life-size
    model, whose planning then takes seconds; make_task's ``--time-limit`` still bounds it.
    ``time_budget_s``: work seconds (None: :data:`ORDER_BUDGET_S`); the running make_task's
    limit is checked after the call and its wall cap bounds it (:func:`.progress.capped`): past
    either, make_task ends naming the stage."""
    for body in (*task.parts, *task.obstacles):
        solid_pieces(body.mesh)
    with capped():
        result = plan(task, time_budget_s=ORDER_BUDGET_S if time_budget_s is None else time_budget_s)
    if result.success:
        return
    if result.error_code != ErrorCode.NO_ORDER:  # a timeout or bad input keeps its own code
        why = f"task planning of {task.name} failed: {result.message}"
        raise AssemblyError(why, ErrorCode(result.error_code))
    stuck = _stuck_parts(result.message)
    if stuck is None and "does not stand" in result.message:  # the planner's reason is the measure
        raise _planner_no_order(task.name, result.message)
    raise NoOrderError.of_task(task.name, explain_no_order(task, stuck))


def _planner_no_order(task_name: str, message: str) -> NoOrderError:
    """The planner's ``no assembly order: REASON`` as :class:`NoOrderError` naming the task."""
    head, prefix, reason = message.partition("no assembly order:")
    if prefix and not head:
        return NoOrderError.of_task(task_name, reason.strip())
    return NoOrderError(message.replace(prefix, f"no assembly order for {task_name}:") if prefix else message)


def goal_removals(goal_task: Task, base: str, progress) -> dict:
    """The goal assembly's removal directions (its ``base`` taken out last where it can), in
    :data:`ORDER_BUDGET_S` work seconds, the make_task's limit checked after them and its wall
    cap around them (``progress``: the make_task's :class:`.Progress`): past either make_task
    ends naming the stage, rather than leaving every part without a push direction (which read as "out of
    reach" at every placement)."""
    try:
        with capped():
            return removal_directions(goal_task, ORDER_BUDGET_S, last=(base,), strict=True)
    except PlanTimeoutError:
        progress.check()
        raise AssemblyError(
            "removal directions of the goal assembly: out of time", ErrorCode.TIMEOUT
        ) from None


def _stuck_parts(message: str) -> list[str] | None:
    """The parts the planner's message names before 'cannot', if any."""
    found = re.match(r"no assembly order: (.+?) cannot", message)
    return [n.strip() for n in found.group(1).split(",")] if found else None
