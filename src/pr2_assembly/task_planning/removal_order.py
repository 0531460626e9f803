"""The removal-order search over the blocking graph of :class:`.disassembly.AssemblyModel`, and
its time budget (ROS-free).

A depth-first search over the sets of parts still present: a part may leave a state when
:meth:`AssemblyModel.removal` frees it; dead-end states are remembered, and sets of parts that
can never leave while all are there (:func:`locked_sets`) end a branch at once. ``model`` is
an :class:`.disassembly.AssemblyModel` (not imported: that module re-exports this one's names).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pr2_assembly.model import work_clock

SEARCH_UNITS = 40
"""Work units (:mod:`pr2_assembly.model.work_clock`) one deadline check of the task planner
stands for: one removal query, one blocking-graph entry or one parking test. Measured in process
CPU time on the reference machine (bench/RESULTS.md, detclock): the verified plans of eight
shipped worlds (table, bookshelf, chair, tall_shelf, kits) took 1.3 to 6 ms of CPU a check, so
at 40 units (1.5 ms) a work second is at most about a CPU second of that search."""


class PlanTimeoutError(Exception):
    """The work budget ran out (caught by the planner, reported as ``ErrorCode.TIMEOUT``)."""


def check_deadline(deadline: float) -> None:
    """Count one search step (:data:`SEARCH_UNITS`); raise :class:`PlanTimeoutError` once the
    work clock passes ``deadline`` (s), :class:`~pr2_assembly.model.work_clock.WallCapError`
    once an enclosing wall cap has."""
    work_clock.tick(SEARCH_UNITS)
    work_clock.check_wall()
    if work_clock.units() > deadline:
        raise PlanTimeoutError


@dataclass(frozen=True)
class Disassembly:
    """Result of :func:`disassemble`: removal order with direction indices, or why it got stuck."""

    removals: tuple[tuple[str, int], ...] = ()
    stuck: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return not self.stuck


def disassemble(model, priority, deadline: float = np.inf, last=()) -> Disassembly:
    """Depth-first search for a removal order of every part, trying late ``priority`` parts first.

    ``priority`` is the preferred build order (the paper's heuristic): when it is feasible, the
    search returns exactly its reverse. Dead-end states are remembered; the reported ``stuck``
    parts are those of the first state in which no part could leave. ``last``: parts tried only
    after every other part of a state (default none: the search as it always was). make_task
    passes the base, which stands at its goal while every other part goes in: a removal that
    takes it out first gives insertions into an assembly without it (the cabinet's right door
    lifted off its rods with the body gone).
    """
    last = frozenset(last)
    rank = {name: k for k, name in enumerate(priority)}
    failed: set = set()
    stuck: dict = {}
    locks = locked_sets(model)

    def search(state: frozenset):
        if not state:
            return []
        check_deadline(deadline)
        lock = next((lock for lock in locks if lock <= state), None)
        if lock is not None:  # a dead end however the others leave: do not try them all
            failed.add(state)
            if not stuck:
                stuck.update({name: model.removal(name, state)[1] for name in sorted(lock)})
            return None
        reasons = {}
        for name in sorted(state, key=lambda n: (n in last, -rank[n])):
            k, why = model.removal(name, state)
            rest = state - {name}
            if k is None or rest in failed:
                reasons[name] = why or "every order after its removal gets stuck"
                continue
            tail = search(rest)
            if tail is not None:
                return [(name, k), *tail]
        failed.add(state)
        if not stuck:
            stuck.update(reasons)
        return None

    removals = search(frozenset(rank))
    return Disassembly(tuple(removals)) if removals is not None else Disassembly(stuck=stuck)


def locked_sets(model) -> list[frozenset]:
    """Parts that can never leave while all of them are there: one blocked by obstacles along
    every direction, or two each blocked along every direction by the other (or obstacles).

    A state holding one of these sets is a dead end whatever the other parts do, so the search
    stops there instead of trying every order of the others first (31 free table legs beside
    two that interpenetrate: 2^31 states).
    """
    names = sorted(model.block_parts)

    def never_free(name: str, others: frozenset) -> bool:
        ways = zip(model.block_parts[name], model.block_obstacles[name])
        return all(obstacles or parts & others for parts, obstacles in ways)

    locks = [frozenset([n]) for n in names if never_free(n, frozenset())]
    alone = {n for lock in locks for n in lock}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if (
                a not in alone
                and b not in alone
                and never_free(a, frozenset([b]))
                and never_free(b, frozenset([a]))
            ):
                locks.append(frozenset([a, b]))
    return locks
