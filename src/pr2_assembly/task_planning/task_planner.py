"""Task planning: the order of moves (issue 3, paper section IV.B).

``plan(task, method=...)`` returns a :class:`pr2_assembly.model.plan_types.TaskPlan`:

* ``"heuristic"`` - the paper's planner. Each part is its lowest corner point at the goal (the
  lowest mesh vertex; ties go to the smallest x, then y). Parts go bottom to top; among parts as
  low as each other (``EQUAL_HEIGHT_M``) the one farther from the robot goes first, then by name.
  *Inner* parts go last: a part is inner when no part or obstacle lies within 5 mm
  under its lowest corner (the paper's "not directly above another object") and it lies between
  other parts (pieces of other parts within 5 mm on both sides along x or y). The
  second condition is ours: the bookshelf's slotted top and the table's overhanging top board also
  have nothing under their lowest corner, but they are the outer frame, not inner boards.
* ``"verified"`` (default) - assembly by disassembly (:mod:`.disassembly`), searching
  the heuristic order first, so it is returned unchanged whenever it is feasible.

Both methods add the preparing stage: parts that block the build order from the initial state (a
part in another's goal or way in, a part resting on one that must move, a part walled in) go to
the parking lot first, top-down, each on a free slot resting on its lowest face. Planning is
deterministic; ``seed`` is accepted for the common planner signature and unused.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from pr2_assembly.model import work_clock
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.ordering import quantised
from pr2_assembly.model.plan_types import STAGE_BUILD, STAGE_PREPARE, Step, TaskPlan
from pr2_assembly.task_planning import free_flying
from pr2_assembly.task_planning.boxes import Boxes, body_boxes
from pr2_assembly.task_planning.disassembly import WORLD_DIRECTIONS, AssemblyModel, clear_distance
from pr2_assembly.task_planning.inner_test import between_parts, directly_above, lowest_corner
from pr2_assembly.task_planning.occupancy import is_off, occupants
from pr2_assembly.task_planning.removal_order import PlanTimeoutError, check_deadline, disassemble
from pr2_assembly.task_planning.rocking import rock_reason
from pr2_assembly.task_planning.standing import topple_reason
from pr2_assembly.task_planning.support import resting_on, resting_rotation
from pr2_assembly.task_planning.sweeps import sweep_hits

LOG = logging.getLogger(__name__)
METHODS = ("verified", "heuristic")
EQUAL_HEIGHT_M = 2e-3
# Free band around a parking slot: the open PR2 fingers reach ~3.2 cm past the faces of a part
# they straddle, and the arm planner pads them by 5 mm, so neighbours must stay 4.5 cm away.
SLOT_CLEARANCE_M = 0.045
SLOT_GRID_M = 0.01
DEPART_MARGIN_M = 0.02  # a depart sweep runs the part's own extent plus this
_SEAM_M = 1e-4
DOWN = np.array([0.0, 0.0, -1.0])


def inner_parts(model: AssemblyModel) -> set:
    """Names of the inner parts (see the module docstring)."""
    out = set()
    for part in model.task.parts:
        others = Boxes.concat([b for n, b in model.goal.items() if n != part.name])
        if not directly_above(lowest_corner(part), model.goal_all, part.name) and between_parts(
            model.goal[part.name], others
        ):
            out.add(part.name)
    return out


def heuristic_order(model: AssemblyModel) -> tuple[list[str], set]:
    """The paper's build order over every part, and the set of inner parts."""
    inner = inner_parts(model)
    robot = model.task.robot  # None: a free-flying task under gravity (nearest to the origin first)
    base = robot.base_pose[:2, 3] if robot is not None else np.zeros(2)
    corners = {p.name: lowest_corner(p) for p in model.task.parts}
    order = []
    for group_inner in (False, True):
        group = [n for n in corners if (n in inner) == group_inner]
        names = sorted(group, key=lambda n: (quantised(corners[n][2]), n))  # equal heights: by name
        while names:
            level = [n for n in names if corners[n][2] <= corners[names[0]][2] + EQUAL_HEIGHT_M]
            far = {n: round(float(np.linalg.norm(corners[n][:2] - base)), 3) for n in level}
            order += sorted(level, key=lambda n: (-far[n], n))
            names = [n for n in names if n not in level]
    return order, inner


def check_order(model: AssemblyModel, order) -> tuple[dict, list[str]]:
    """Insertion direction index per part along ``order`` (None if blocked) and what is infeasible.

    Placing a part only adds support for the others, so each part is checked once, as it is placed.
    """
    directions, problems = {}, []
    for k, name in enumerate(order):
        before = set(order[:k])
        directions[name] = model.free_direction(name, before)
        if directions[name] is None:
            blockers = ", ".join(sorted(model.blockers(name, before)))
            problems.append(
                f"{name} cannot go in after the parts before it: every way is blocked by {blockers}"
            )
        for other, why in model.unsupported([name], before | {name}).items():
            problems.append(f"{other} is not supported when it is placed ({why})")
        toppled = topple_reason(model, before | {name})
        if toppled:
            problems.append(f"the assembly does not stand once {name} is placed: {toppled}")
        rocked = rock_reason(model, before, name)
        if rocked:
            problems.append(f"the assembly rocks over once {name} is placed: {rocked}")
    return directions, problems


# ----------------------------------------------------------------------------- preparing stage


class PrepareError(Exception):
    """The initial state cannot be cleared or a part cannot leave its start (message names parts)."""


@dataclass(eq=False)
class _State:
    """Current pose (4x4) of every part, during the preparing and building simulation."""

    model: AssemblyModel
    poses: dict

    def boxes(self, name: str) -> Boxes:
        return self.model.boxes(name, self.poses[name])

    def others(self, name: str, skip=()) -> Boxes:
        return Boxes.concat([self.boxes(n) for n in self.poses if n != name and n not in skip])

    def resting_on(self, name: str) -> set:
        """Parts carried by ``name`` at their current poses."""
        return resting_on(self.others(name), self.boxes(name))

    def depart(self, name: str) -> tuple[np.ndarray | None, set]:
        """First free straight way out of the current pose (prefer +z), else None and the blockers."""
        moving = self.boxes(name)
        static = Boxes.concat([self.others(name), self.model.obstacles])
        lo, hi = moving.bounds()
        blockers = set()
        for direction in WORLD_DIRECTIONS:
            distance = float(np.abs(direction) @ (hi - lo)) + DEPART_MARGIN_M
            hits = sweep_hits(moving, direction, distance, static, exact_boxes=self.model.exact_boxes)
            if not hits:
                return direction.copy(), set()
            blockers |= hits
        return None, blockers


def _way_in_blockers(model: AssemblyModel, name: str, direction, state: _State, placed: set) -> set:
    """Not-yet-built parts lying in the goal of ``name`` or on its straight way in."""
    direction = -DOWN if direction is None else direction
    lo, hi = model.goal[name].bounds()
    pending = state.others(name, skip=placed)
    distance = clear_distance(lo, hi, model.bounds, direction)
    hits = sweep_hits(model.goal[name], direction, distance, pending, exact_boxes=model.exact_boxes)
    at_goal = {n for n, pose in state.poses.items() if not is_off(pose, model.task.part(n).goal)}
    return hits | occupants(model.goal[name], pending, skip=at_goal)


def _conflicts(model: AssemblyModel, order, removal: dict, park: dict) -> dict:
    """Simulate the build from the initial state minus ``park``; parts to park next, with reasons."""
    state = _State(model, {p.name: p.initial for p in model.task.parts if p.name not in park})
    placed: set = set()
    for name in order:
        if name in park or model.task.part(name).needs_move:
            found = _blocking_now(model, name, removal[name], state, placed, name in park)
            if found:
                return found
            state.poses[name] = model.task.part(name).goal
        placed.add(name)
    return {}


def _blocking_now(model, name: str, removal, state: _State, placed: set, parked: bool) -> dict:
    """What stops ``name`` from moving to its goal now: ``{part to park: reason}``."""
    blockers = _way_in_blockers(model, name, removal, state, placed)
    if blockers:
        return {q: f"occupies the goal or the way in of {name}" for q in blockers}
    if parked:
        return {}
    carried = state.resting_on(name)
    if carried - placed:
        return {q: f"rests on {name}, which must move" for q in carried - placed}
    depart, walls = state.depart(name)
    walls -= placed | model.obstacle_names
    if depart is None and walls:
        return {q: f"blocks the way out of {name}" for q in walls}
    if carried or depart is None:
        return {name: "cannot leave its start once the build has begun"}
    return {}


def park_set(model: AssemblyModel, order, removal: dict, deadline: float = np.inf) -> dict:
    """``{part: reason}`` of the parts the preparing stage must move to the parking lot."""
    initial = _State(model, {p.name: p.initial for p in model.task.parts})
    carriers = {p.name: set() for p in model.task.parts}
    for name in carriers:
        for q in initial.resting_on(name):
            carriers[q].add(name)
    park: dict = {}
    while True:
        check_deadline(deadline)
        grown = True
        while grown:
            extra = {
                q: f"rests on {', '.join(sorted(c & set(park)))}, which is parked"
                for q, c in carriers.items()
                if q not in park and c & set(park)
            }
            park.update(extra)
            grown = bool(extra)
        found = _conflicts(model, order, removal, park)
        if not found:
            return park
        park.update(found)


def find_slot(state: _State, name: str) -> np.ndarray | None:
    """A parking pose (4x4) on the lot: inside it, on its surface, clear of obstacles, of every
    part's current pose and goal by ``SLOT_CLEARANCE_M``; the first free cell, x then y ascending."""
    model, lot = state.model, state.model.task.parking_lot
    pose = np.eye(4)
    pose[:3, :3] = resting_rotation(model.task.part(name), state.poses[name])
    lo, hi = body_boxes(name, model.pieces[name], pose).bounds()
    keep_out = Boxes.concat([state.others(name), *model.goal.values()])
    xs = np.arange(lot.lower[0] - lo[0], lot.upper[0] - hi[0] + 1e-9, SLOT_GRID_M)
    ys = np.arange(lot.lower[1] - lo[1], lot.upper[1] - hi[1] + 1e-9, SLOT_GRID_M)
    z = lot.z - lo[2] + _SEAM_M
    rises = (keep_out.hi[:, 2] > lo[2] + z) & (keep_out.lo[:, 2] < hi[2] + z)
    for x in xs:
        for y in ys:
            t = np.array([x, y])
            near = (keep_out.lo[:, :2] - SLOT_CLEARANCE_M < hi[:2] + t) & (
                keep_out.hi[:, :2] + SLOT_CLEARANCE_M > lo[:2] + t
            )
            if np.any(rises & near.all(axis=1)):
                continue
            pose[:3, 3] = (x, y, z)
            if not sweep_hits(body_boxes(name, model.pieces[name], pose), DOWN, 0.0, model.obstacles):
                return pose.copy()
    return None


def _prepare(state: _State, park: dict) -> list[Step]:
    """Park the parts of ``park`` top-down (a part goes once nothing rests on it and it can leave)."""
    if park and state.model.task.parking_lot is None:
        raise PrepareError(f"{', '.join(sorted(park))} must be parked but the task has no parking lot")
    steps, remaining = [], set(park)
    while remaining:
        for name in sorted(remaining, key=lambda n: (-quantised(state.boxes(n).bounds()[0][2]), n)):
            depart = None if state.resting_on(name) else state.depart(name)[0]
            if depart is not None:
                break
        else:
            raise PrepareError(
                f"cannot clear the start: {', '.join(sorted(remaining))} are buried or walled in"
            )
        slot = find_slot(state, name)
        if slot is None:
            raise PrepareError(f"no free parking slot for {name} on the parking lot")
        steps.append(
            Step(name, STAGE_PREPARE, state.poses[name], slot, depart, DOWN.copy(), "park: " + park[name])
        )
        state.poses[name] = slot
        remaining.discard(name)
    return steps


def _axis_name(vector: np.ndarray) -> str:
    for axis, label in enumerate("xyz"):
        if abs(abs(vector[axis]) - 1.0) < 1e-9:
            return ("+" if vector[axis] > 0 else "-") + label
    return str(np.round(vector, 3).tolist())


def sequence(model: AssemblyModel, order, removal: dict, inner: set, deadline: float = np.inf) -> list[Step]:
    """Prepare steps (parking) then build steps along ``order``; ``removal[p]`` is p's way out."""
    park = park_set(model, order, removal, deadline)
    state = _State(model, {p.name: p.initial for p in model.task.parts})
    steps = _prepare(state, park)
    placed = set()
    for name in order:
        part = model.task.part(name)
        placed.add(name)
        if name not in park and not part.needs_move:
            continue
        depart, blockers = state.depart(name)
        if depart is None:
            raise PrepareError(f"{name} cannot leave its start: blocked by {', '.join(sorted(blockers))}")
        approach = DOWN.copy() if removal[name] is None else -removal[name] + 0.0
        carriers = sorted(set(model.support[name].owners) & (placed | model.obstacle_names))
        way_in = _axis_name(approach) if removal[name] is not None else "-z, but no straight way in is free"
        reason = f"on {', '.join(carriers) or 'nothing'}; in along {way_in}"
        reason += "; inner part, after the frame" if name in inner else ""
        steps.append(Step(name, STAGE_BUILD, state.poses[name], part.goal, depart, approach, reason))
        state.poses[name] = part.goal
    return steps


# ----------------------------------------------------------------------------- entry point


def plan(task, *, method: str = "verified", time_budget_s: float = 10.0, seed: int = 0) -> TaskPlan:
    """Order the moves of ``task``: preparing stage (parking) then building stage.

    Parameters
    ----------
    task : pr2_assembly.model.task.Task
    method : ``"verified"`` (assembly by disassembly) or ``"heuristic"`` (the paper's order).
    time_budget_s : float
        Work budget (work seconds, :mod:`pr2_assembly.model.work_clock`: search steps counted);
        running out gives ``ErrorCode.TIMEOUT``. The wall-clock safety cap is
        :func:`~pr2_assembly.model.work_clock.cap_for` of it.
    seed : int
        Unused (planning is deterministic).

    Raises
    ------
    RequestError
        For an unknown ``method``.
    WallCapError
        The wall-clock safety cap passed (``ErrorCode.TIMEOUT``; the run fails).
    """
    if method not in METHODS:
        raise RequestError(f"unknown task planning method {method!r} (expected one of {', '.join(METHODS)})")
    start = time.perf_counter()
    try:
        with work_clock.capped_call(time_budget_s, "task planning"):
            result = _plan(task, method, work_clock.deadline(time_budget_s))
    except PlanTimeoutError:  # work, not wall time: no busy-cores note (the wall cap has one)
        message = f"time budget of {time_budget_s:.1f} s exceeded"
        result = TaskPlan(False, message, ErrorCode.TIMEOUT, method=method)
    elapsed = time.perf_counter() - start
    LOG.info("task %s (%s): %s [%.3f s]", task.name, method, result.message, elapsed)
    return replace(result, planning_time_s=elapsed)


def _plan(task, method: str, deadline: float) -> TaskPlan:
    if task.robot is None and not task.gravity:
        return free_flying.plan(task, method)
    model = AssemblyModel(task).build(deadline)
    order, inner = heuristic_order(model)
    directions, problems = check_order(model, order)
    feasible = not problems
    notes = [
        f"heuristic order: {', '.join(order)}" + (f" (inner: {', '.join(sorted(inner))})" if inner else "")
    ]
    notes = tuple(notes + ([f"heuristic infeasible: {p}" for p in problems] or ["heuristic order feasible"]))
    failure = partial(
        TaskPlan, False, error_code=ErrorCode.NO_ORDER, method=method, heuristic_feasible=feasible
    )
    removals, why = (
        _verified(model, order, deadline) if method == "verified" else ((), _unsupported_goal(model))
    )
    if why:
        return failure(why, notes=notes)
    if removals:
        order, directions = [name for name, _ in reversed(removals)], dict(removals)
    removal = {n: (model.directions[n][k] if k is not None else None) for n, k in directions.items()}
    try:
        steps = sequence(model, order, removal, inner, deadline)
    except PrepareError as exc:
        return failure(str(exc), notes=notes)
    n_prep = sum(s.stage == STAGE_PREPARE for s in steps)
    message = (
        f"{len(steps)} steps ({n_prep} prepare, {len(steps) - n_prep} build), {method}; heuristic order "
    )
    message += "feasible" if feasible else "infeasible (see notes)"
    return TaskPlan(True, message, ErrorCode.SUCCESS, tuple(steps), method, feasible, notes)


def _unsupported_goal(model: AssemblyModel) -> str:
    """Why the goal assembly cannot stand, or ''."""
    everything = [p.name for p in model.task.parts]
    unsupported = model.unsupported(everything, set(everything))
    if not unsupported:
        toppled = topple_reason(model, everything)
        return f"no assembly order: the goal assembly does not stand ({toppled})" if toppled else ""
    why = "; ".join(f"{n}: {w}" for n, w in unsupported.items())
    return f"no assembly order: {', '.join(unsupported)} cannot be supported at the goal ({why})"


def _verified(model: AssemblyModel, order, deadline: float) -> tuple[tuple, str]:
    """(removals ``((part, direction index), ...)``, '') or ((), why no order exists)."""
    unsupported = _unsupported_goal(model)
    if unsupported:
        return (), unsupported
    result = disassemble(model, order, deadline)
    if result.success:
        return result.removals, ""
    why = "; ".join(f"{n} {w}" for n, w in sorted(result.stuck.items()))
    return (), f"no assembly order: {', '.join(sorted(result.stuck))} cannot be taken apart ({why})"
