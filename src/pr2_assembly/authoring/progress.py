"""make_task's progress and time limit: one log line per stage, part and placement tier, a
heartbeat at least every :data:`HEARTBEAT_S`, and a :class:`TimeLimitError` naming the stage.

The limit is *work* seconds, counted on the planners' clock (:mod:`pr2_assembly.model.work_clock`:
its planner units and its geometry units, :func:`~pr2_assembly.model.work_clock.all_units`), so
the same model on the same seed is written or refused at the same stage on an idle or a loaded
machine. Wall time is only an outer cap, :func:`cap_for` of the limit (``max(60 s, 30 x limit)``):
past it make_task fails with a ``WallCapError``
naming the stage (work that is not counted, such as a convex decomposition in its child process, is
bounded by it). The cap is wide because a work second is only 0.35 to 0.7 CPU s of make_task (its
numpy is not counted) and a loaded machine gives a process a fraction of a core: at load 5 to 10 the
wall took 10.4 to 11.3 times the work (desk, square_table). So a refusal by the cap at the default
limit of 120 work s can take up to an hour of wall time; a refusal by the limit comes at its count.
"""

from __future__ import annotations

import logging
import math
import time
from contextlib import contextmanager
from contextvars import ContextVar

from pr2_assembly.model import solids, work_clock
from pr2_assembly.model.busy_cores import busy_note
from pr2_assembly.model.errors import AssemblyError, ErrorCode

LOG = logging.getLogger("pr2_assembly.make_task")
HEARTBEAT_S = 5.0
DEFAULT_TIME_LIMIT_S = 120.0  # work seconds
CAP_FACTOR = 30.0  # make_task's wall cap is this many times its limit ...
CAP_MIN_S = 60.0  # ... and at least this long


def cap_for(limit_s: float) -> float:
    """make_task's wall cap (s) for a limit of ``limit_s`` work seconds."""
    return max(CAP_MIN_S, CAP_FACTOR * float(limit_s))


class TimeLimitError(AssemblyError):
    """make_task ran past its time limit (the message names the stage)."""

    code = ErrorCode.TIMEOUT


class Progress:
    """Work-clock limit, wall cap and progress lines of one make_task run (``limit_s``: work
    seconds; None: no limit and no cap)."""

    def __init__(self, limit_s: float | None = DEFAULT_TIME_LIMIT_S):
        self.limit_s = limit_s
        self.start = self.last = time.perf_counter()
        self.cpu_start = time.process_time()
        self.start_units = work_clock.all_units()
        self.stage_name = "starting"
        self.detail = ""  # the last tick's

    @property
    def elapsed_s(self) -> float:
        """Wall seconds since the start."""
        return time.perf_counter() - self.start

    @property
    def end_units(self) -> float:
        """The count (all units) at which the limit is reached (inf without one)."""
        return math.inf if self.limit_s is None else self.start_units + work_clock.units_for(self.limit_s)

    @property
    def cap_s(self) -> float:
        """The wall cap (s): :func:`cap_for` of the limit."""
        return math.inf if self.limit_s is None else cap_for(self.limit_s)

    @property
    def work_s(self) -> float:
        """Work seconds counted since the start (planner and geometry units)."""
        return (work_clock.all_units() - self.start_units) / work_clock.UNITS_PER_S

    def wall_left_s(self) -> float:
        """Wall seconds until the outer cap (inf without a limit): the cap of a planning call
        inside make_task (:func:`capped`)."""
        return max(self.cap_s - self.elapsed_s, 0.0)

    def stage(self, name: str) -> None:
        """Enter stage ``name``: one line, and the time limit checked."""
        self.stage_name, self.detail = name, ""
        self.check()
        self._line(name)

    def tick(self, detail: str) -> None:
        """Inside a stage: the time limit checked, a line when none came for ``HEARTBEAT_S``."""
        self.detail = detail
        self.beat()

    def beat(self, inner: str = "") -> None:
        """Deeper inside the current :meth:`tick` (``inner``: where, e.g. ``hold 3/20``): the
        time limit checked, the heartbeat line naming the tick's detail and ``inner``."""
        self.check()
        self._heartbeat(inner)

    def waiting(self, what: str) -> None:
        """The waiting hook of a convex decomposition (``what``: the piece): only the wall cap
        checked, and the heartbeat line. The limit is not: the hook runs at wall-clock moments
        (every poll of the child), so checking the count there could end make_task at another
        stage idle and loaded; the next :meth:`tick` or :meth:`stage` checks it."""
        self._check_cap()
        self._heartbeat(what)

    def done(self, what: str) -> None:
        """The last line (``what`` happened), with the wall and work seconds; nothing checked:
        the work is done."""
        self._line(what)

    def check(self) -> None:
        """Raise :class:`TimeLimitError` once the counted work reached the limit, and
        :class:`~pr2_assembly.model.work_clock.WallCapError` once the wall cap passed."""
        if work_clock.all_units() >= self.end_units:
            raise TimeLimitError(
                f"time limit of {self.limit_s:g} s reached while {self.stage_name} "
                f"(--time-limit, work seconds; {self.work_s:.0f} work s, {self.elapsed_s:.0f} s wall)"
            )
        self._check_cap()

    def _check_cap(self) -> None:
        """Raise :class:`~pr2_assembly.model.work_clock.WallCapError` once the wall cap passed."""
        if self.elapsed_s > self.cap_s:
            note = busy_note(self.elapsed_s, time.process_time() - self.cpu_start)
            raise work_clock.WallCapError(
                f"{work_clock.WALL_CAP_NOTE}: make_task ran past {self.cap_s:.1f} s of wall time while "
                f"{self.stage_name} (--time-limit {self.limit_s:g} work s, {self.work_s:.0f} counted){note}"
            )

    def _heartbeat(self, inner: str) -> None:
        """The heartbeat line (the tick's detail and ``inner``) when none came for ``HEARTBEAT_S``."""
        if time.perf_counter() - self.last >= HEARTBEAT_S:
            where = ", ".join(text for text in (self.detail, inner) if text)
            self._line(f"{self.stage_name}: {where}" if where else self.stage_name)

    def _line(self, text: str) -> None:
        self.last = time.perf_counter()
        LOG.info("[%5.1f s] %s (%.1f work s)", self.elapsed_s, text, self.work_s)


_CURRENT: ContextVar[Progress | None] = ContextVar("make_task_progress", default=None)


def current() -> Progress:
    """The running make_task's progress (a limitless one outside make_task)."""
    return _CURRENT.get() or Progress(None)


@contextmanager
def capped():
    """The enclosed planning call, its work budget its own, under a wall cap of the running
    make_task's wall time left (:meth:`Progress.wall_left_s`; none outside make_task); the limit
    is checked after it (its work counts in the limit), so past the limit or the cap make_task
    ends naming the stage. Any exception the call raises once the count is past the limit (or
    the cap passed) becomes that :class:`TimeLimitError` (or ``WallCapError``): the call's own
    error is then an effect of where it stopped. No budget is cut: a planning call answers the
    same whenever it runs."""
    progress = current()
    try:
        with work_clock.wall_cap(progress.wall_left_s(), "make_task --time-limit"):
            yield
    except Exception:
        progress.check()  # the limit's own error, naming the stage, before the call's
        raise
    progress.check()


def running(progress: Progress):
    """Make ``progress`` the current one, and its :meth:`~Progress.waiting` the hook of every
    convex decomposition inside it (so the wall cap stops a long one and names the stage);
    returns the token for :func:`finished`."""
    return _CURRENT.set(progress), solids.WAITING_HOOK.set(progress.waiting)


def finished(token) -> None:
    """Undo :func:`running`: ``token`` is its (progress, waiting hook) pair of ContextVar tokens."""
    current_token, hook_token = token
    solids.WAITING_HOOK.reset(hook_token)
    _CURRENT.reset(current_token)
