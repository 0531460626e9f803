"""The work clock: planning decisions bounded by counted work, never by wall time.

Every choice that shapes a plan (when a search gives up, when a margin relaxes, how long a path
is smoothed, whether another grasp or seed is tried) reads this thread's count of work units
(validity checks, collision queries, IK calls: :func:`tick`, :func:`units`), budgets in *work
seconds* converted to units at the fixed rate :data:`UNITS_PER_S`. The count depends only on
the inputs and the seed, so the same seed gives the same plan on any machine at any load. The
budgets keep their units (s): a budget of 8 s is 8 work seconds, about 8 wall seconds on an
idle reference machine.

Wall time only bounds a call from outside (:func:`wall_cap`): when the cap passes, the call
raises :class:`WallCapError` (``ErrorCode.TIMEOUT``, one line) at the next :func:`check_wall`,
and the run fails; it never goes on with a different choice. OMPL searches see the cap through
their termination condition (:func:`expired`) and raise right after ``solve``.

Budgets are integers: :func:`deadline` is the count now plus the budget's units (rounded up
once), so a search stops on the same check whatever the count was when its call began (the
first or the hundredth request to a node). The count and the caps belong to the calling thread:
a ROS node serves two calls at once (one thread each), and neither counts the other's work or
sees the other's cap.
"""

from __future__ import annotations

import functools
import math
import threading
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
# Geometry work the planners' budgets never read (:func:`tick_geometry`), for make_task's limit.
# Each weight is at most the least exclusive process CPU its call took on the reference machine
# (2026-12-25, FurnitureBench desk, square_table, drawer and cabinet at scale 1; bench/RESULTS.md
# mtclock), in units of 1 / UNITS_PER_S s (37 us): a ray cast 124 to 149 us on a small mesh,
# 214 to 293 us on a large one; a BVH 3.8 to 4.3 us a triangle; an FCL broad-phase query 122 to
# 1400 us; a contact sorted 1.6 to 3.3 us; a triangle-piece pair measured 1.7 to 3 ms; a
# contact-depth call's own work 1.8 to 5.3 ms. So a work second is at most a CPU second here too.
RAY_UNITS = 3  # one ray against a mesh of fewer than gripper._GROUPED_FROM triangles
GROUPED_RAY_UNITS = 5  # one ray against a larger mesh (its triangles grouped by cells first)
BVH_FACES_PER_UNIT = 10  # triangles of a BVH built per unit (collision._fcl_geometry)
BROAD_PHASE_UNITS = 3  # one FCL manager query (interrupts.c_callback_call)
CONTACT_DEPTH_UNITS = 45  # one CollisionWorld.contact_depths call, its sorting and pairs aside
CONTACTS_PER_UNIT = 24  # FCL contacts sorted by owner per unit
DEPTH_PAIR_UNITS = 40  # one triangle-piece pair measured (contact_depth.deepest_pair)
WALL_CAP_FACTOR = 10.0  # a call's wall cap is this many times its work budget ...
WALL_CAP_MIN_S = 60.0  # ... and at least this long (a loaded CI machine is ~3x slower)
WALL_CAP_NOTE = "wall-clock safety cap"  # every cap's message starts with this


class _ThreadClock(threading.local):
    """One thread's count and caps (a node serves each call on a thread of its own)."""

    def __init__(self):
        self.units = 0
        self.geometry = 0  # units of :func:`tick_geometry`: no planner budget reads them
        self.caps: list[tuple[float, float, str, float]] = []  # (wall end, cap s, what, cpu start)


_clock = _ThreadClock()


_MEMOS: dict[str, tuple] = {}  # name -> (a cache whose misses count units, its lock or None)


def memo(name: str, kind=dict, lock=None) -> dict:
    """A new cache (a ``kind()``, a dict or an OrderedDict) registered under ``name``, cleared by
    :func:`fresh_memos` (holding ``lock``, the one its module takes round its reads, if any).
    Every cache whose misses count units must be one: a hit counts nothing, so a warm cache
    would make make_task's count (and its limit's verdict) hang on what the process ran before."""
    if name in _MEMOS:
        raise ValueError(f"work_clock.memo: {name!r} registered twice")
    cache = kind()
    _MEMOS[name] = (cache, lock)
    return cache


def fresh_memos() -> None:
    """Empty every :func:`memo` cache (make_task's start: its count a function of its inputs).

    In place (``clear``), so a module's reference stays the registered cache."""
    for cache, lock in _MEMOS.values():
        if lock is None:
            cache.clear()
        else:
            with lock:
                cache.clear()


@contextmanager
def uncounted():
    """Count nothing of the enclosed work on this thread (a once-a-process warm-up, which a
    later run would not count)."""
    saved = _clock.units, _clock.geometry
    try:
        yield
    finally:
        _clock.units, _clock.geometry = saved


class WallCapError(AssemblyError):
    """A call's wall-clock safety cap passed: the run fails (no other choice is tried)."""

    code = ErrorCode.TIMEOUT


def tick(units: int = 1) -> None:
    """Count ``units`` of work (one validity check, collision query or IK call each)."""
    _clock.units += units


def units() -> int:
    """Work units counted on this thread so far."""
    return _clock.units


def tick_geometry(units: int) -> None:
    """Count ``units`` of geometry work (ray casts, BVH builds, FCL queries, contact depths).

    Kept apart from :func:`units`: the planners' budgets were calibrated without it, and a
    budget that read it would end on another check, so every plan would change. make_task's
    ``--time-limit`` reads both (:func:`all_units`): its work is mostly geometry.
    """
    _clock.geometry += units


def all_units() -> int:
    """Every unit counted on this thread: the planners' (:func:`units`) and the geometry's."""
    return _clock.units + _clock.geometry


def units_for(seconds: float) -> int:
    """The work units of ``seconds`` (s) of work, rounded up (a budget of 8 s is 216,000 units).

    The product is rounded to 1e-6 first, so 113 / UNITS_PER_S s is 113 units, not 114; an
    infinite budget stays infinite (never ends).
    """
    product = float(seconds) * UNITS_PER_S
    return math.ceil(round(product, 6)) if math.isfinite(product) else product


def deadline(seconds: float) -> int:
    """The count (units) at which a budget of ``seconds`` work seconds from now ends.

    An integer, so ``units() >= deadline(b)`` is true on the same check of a call whatever the
    count was when the call began.
    """
    return units() + units_for(seconds)


def passed(end) -> bool:
    """True once the count reached ``end`` (units, from :func:`deadline`; ``math.inf``: never)."""
    return units() >= end


def left_s(end) -> float:
    """Work seconds left until ``end`` (units; negative once it passed)."""
    return (end - units()) / UNITS_PER_S


def spent_s(start: int) -> float:
    """Work seconds counted since ``start`` (units, a former :func:`units`)."""
    return (units() - start) / UNITS_PER_S


_OMPL = threading.RLock()


def one_search_at_a_time(search):
    """Run the decorated OMPL search (seeding to the end) while no other thread runs one.

    OMPL's seed generator is one per process: two searches seeding and allocating RNGs at once
    (a node's two calls) would take each other's seeds and plan differently for the same seed.
    The checks are Python (they hold the GIL), so the two calls lose no parallelism.
    """

    @functools.wraps(search)
    def alone(*args, **kwargs):
        with _OMPL:
            return search(*args, **kwargs)

    return alone


def cap_for(budget_s: float) -> float:
    """The wall cap (s) of a call with a work budget of ``budget_s`` (s)."""
    return max(WALL_CAP_MIN_S, WALL_CAP_FACTOR * float(budget_s))


@contextmanager
def wall_cap(seconds: float, what: str):
    """Bound the enclosed call by ``seconds`` of wall time; ``what`` names it in the message.

    Caps nest: the innermost one that passed is reported.
    """
    caps = _clock.caps
    caps.append((time.perf_counter() + float(seconds), float(seconds), what, time.process_time()))
    try:
        yield
    finally:
        caps.pop()


def capped_call(budget_s: float, what: str):
    """:func:`wall_cap` of a call with a work budget of ``budget_s`` (s): :func:`cap_for` of it."""
    return wall_cap(cap_for(budget_s), what)


def expired() -> bool:
    """True once any enclosing wall cap has passed (cheap: for OMPL's termination condition)."""
    caps = _clock.caps
    return bool(caps) and time.perf_counter() > min(end for end, *_ in caps)


def cap_left_s() -> float:
    """Wall seconds until the innermost enclosing cap passes (``math.inf`` without one; a client
    waits no longer than this for a node's answer)."""
    caps = _clock.caps
    return min(end for end, *_ in caps) - time.perf_counter() if caps else math.inf


def check_wall() -> None:
    """Raise :class:`WallCapError` if an enclosing wall cap has passed."""
    caps = _clock.caps
    if not caps:
        return
    wall = time.perf_counter()
    for end, seconds, what, cpu in reversed(caps):
        if wall > end:
            note = busy_note(seconds + wall - end, time.process_time() - cpu)
            raise WallCapError(f"{WALL_CAP_NOTE}: {what} ran past {seconds:.1f} s of wall time{note}")


def is_wall_cap(message: str) -> bool:
    """True if a failure's ``message`` is a wall cap's (no retry can give the same plan sooner)."""
    return WALL_CAP_NOTE in message


def until(end: int):
    """An OMPL termination condition: true once the count reaches ``end`` (units) or a cap passed.

    OMPL evaluates it between its iterations (no thread), so the stop falls on the same check on
    any machine; a cap's stop becomes :class:`WallCapError` in :func:`solve` (call
    :func:`check_wall` after any other OMPL call given it).
    """
    from ompl import base

    return base.PlannerTerminationCondition(lambda: _clock.units >= end or expired())


def solve(setup, seconds: float):
    """``setup.solve`` until its first exact solution or ``seconds`` of work (at least 27 units).

    The validity checker must :func:`tick`. Returns OMPL's status; raises :class:`WallCapError`
    when an enclosing wall cap passed during the search.
    """
    from ompl import base

    exact = base.exactSolnPlannerTerminationCondition(setup.getProblemDefinition())
    budget = until(deadline(max(seconds, 1e-3)))  # no threaded planner (PRM) is accepted
    status = setup.solve(base.plannerOrTerminationCondition(budget, exact))
    check_wall()
    return status
