"""The work clock: planning decisions bounded by counted work, never by wall time.

Every choice that shapes a plan (when a search gives up, when a margin relaxes, how long a path
is smoothed, whether another grasp or seed is tried) reads :func:`now`, which counts work units
(validity checks, collision queries, IK calls: :func:`tick`) and converts them to *work seconds*
at the fixed rate :data:`UNITS_PER_S`. The count depends only on the inputs and the seed, so the
same seed gives the same plan on any machine at any load. The budgets keep their units (s):
a budget of 8 s is 8 work seconds, about 8 wall seconds on an idle reference machine.

Wall time only bounds a call from outside (:func:`wall_cap`): when the cap passes, the call
raises :class:`WallCapError` (``ErrorCode.TIMEOUT``, one line) at the next :func:`check_wall`,
and the run fails; it never goes on with a different choice. OMPL searches see the cap through
their termination condition (:func:`expired`) and raise right after ``solve``.

The counter is one per process: planning is single-threaded (the pipeline's calls run one
after another), and a call's own budget is measured as the difference of two :func:`now`.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

from pr2_assembly.model.busy_cores import busy_note
from pr2_assembly.model.errors import AssemblyError, ErrorCode

# What one call of each kind counts: about its cost in part validity checks (one unit), measured
# in process CPU time (what load does not inflate) on the reference machine (2 shared cores,
# 2026-12-25, the `table` world's seed-0 plan, bench/RESULTS.md detclock): a part check 38 us,
# an arm collision check 520 us, an IK query 170 us, an IK pan sweep (ik_all) 830 us.
CHECK_UNITS = 1  # one part pose against the world (an OMPL SE(3), joint or base validity check)
ARM_CHECK_UNITS = 12  # one arm configuration against the world (ArmCollisionChecker.check)
IK_UNITS = 4  # one IK query (ArmKinematics.ik)
IK_SWEEP_UNITS = 20  # every solution on a pan grid (ArmKinematics.ik_all)
# Work units per work second. Measured as above: the SE(3) searches counted 0.97 work s per CPU
# second at this rate (their bare checks; 0.87 with OMPL's own work), the joint moves 0.79, arm
# checks 0.85, IK 0.86: a work second is never more work than a second of an idle reference
# core gave, so every budget covers at least the work its wall seconds did before.
UNITS_PER_S = 27_000.0
WALL_CAP_FACTOR = 10.0  # a call's wall cap is this many times its work budget ...
WALL_CAP_MIN_S = 60.0  # ... and at least this long (a loaded CI machine is ~3x slower)
WALL_CAP_NOTE = "wall-clock safety cap"  # every cap's message starts with this

_units = 0
_caps: list[tuple[float, float, str, float]] = []  # (wall end, cap s, what, cpu start)


class WallCapError(AssemblyError):
    """A call's wall-clock safety cap passed: the run fails (no other choice is tried)."""

    code = ErrorCode.TIMEOUT


def tick(units: int = 1) -> None:
    """Count ``units`` of work (one validity check, collision query or IK call each)."""
    global _units
    _units += units


def units() -> int:
    """Work units counted in this process so far."""
    return _units


def now() -> float:
    """Work seconds counted so far (:data:`UNITS_PER_S` units a second): the planners' clock."""
    return _units / UNITS_PER_S


def cap_for(budget_s: float) -> float:
    """The wall cap (s) of a call with a work budget of ``budget_s`` (s)."""
    return max(WALL_CAP_MIN_S, WALL_CAP_FACTOR * float(budget_s))


@contextmanager
def wall_cap(seconds: float, what: str):
    """Bound the enclosed call by ``seconds`` of wall time; ``what`` names it in the message.

    Caps nest: the innermost one that passed is reported.
    """
    _caps.append((time.perf_counter() + float(seconds), float(seconds), what, time.process_time()))
    try:
        yield
    finally:
        _caps.pop()


def expired() -> bool:
    """True once any enclosing wall cap has passed (cheap: for OMPL's termination condition)."""
    return bool(_caps) and time.perf_counter() > min(end for end, *_ in _caps)


def check_wall() -> None:
    """Raise :class:`WallCapError` if an enclosing wall cap has passed."""
    if not _caps:
        return
    wall = time.perf_counter()
    for end, seconds, what, cpu in reversed(_caps):
        if wall > end:
            note = busy_note(seconds + wall - end, time.process_time() - cpu)
            raise WallCapError(f"{WALL_CAP_NOTE}: {what} ran past {seconds:g} s of wall time{note}")


def is_wall_cap(message: str) -> bool:
    """True if a failure's ``message`` is a wall cap's (no retry can give the same plan sooner)."""
    return WALL_CAP_NOTE in message


def until(end: float):
    """An OMPL termination condition: true once :func:`now` reaches ``end`` (s) or a cap passed.

    OMPL evaluates it between its iterations (no thread), so the stop falls on the same check on
    any machine; a cap's stop becomes :class:`WallCapError` in :func:`solve` (call
    :func:`check_wall` after any other OMPL call given it).
    """
    from ompl import base

    return base.PlannerTerminationCondition(lambda: now() >= end or expired())


THREADED_PLANNERS = frozenset({"PRM"})
"""Planners that evaluate the termination condition on a thread of their own while the calling
thread holds the GIL (a Python condition deadlocks them): they keep a wall-time budget, and
their two racing threads make them nondeterministic anyway (RRTConnect is the default)."""


def solve(setup, seconds: float):
    """``setup.solve`` until its first exact solution or ``seconds`` of work (at least 27 units).

    The validity checker must :func:`tick`. Returns OMPL's status; raises :class:`WallCapError`
    when an enclosing wall cap passed during the search.
    """
    from ompl import base

    exact = base.exactSolnPlannerTerminationCondition(setup.getProblemDefinition())
    if setup.getPlanner().getName() in THREADED_PLANNERS:
        budget = base.timedPlannerTerminationCondition(max(seconds, 1e-3))
    else:
        budget = until(now() + max(seconds, 1e-3))
    status = setup.solve(base.plannerOrTerminationCondition(budget, exact))
    check_wall()
    return status
