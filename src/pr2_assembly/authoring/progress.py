"""make_task's progress and time limit: one log line per stage, part and placement tier, a
heartbeat at least every :data:`HEARTBEAT_S`, and a :class:`TimeLimitError` naming the stage.

The limit is *work* seconds, counted on the planners' clock (:mod:`pr2_assembly.model.work_clock`:
its planner units and its geometry units, :func:`~pr2_assembly.model.work_clock.all_units`), so
the same model on the same seed is written or refused at the same stage on an idle or a loaded
machine. Wall time is only an outer cap, :func:`~pr2_assembly.model.work_clock.cap_for` of the
limit (``max(60 s, 10 x limit)``): past it make_task fails with a ``WallCapError`` naming the stage
(work that is not counted, such as a convex decomposition in its child process, is bounded by it).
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
        """The wall cap (s): :func:`~pr2_assembly.model.work_clock.cap_for` of the limit."""
        return math.inf if self.limit_s is None else work_clock.cap_for(self.limit_s)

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
        if time.perf_counter() - self.last >= HEARTBEAT_S:
            where = ", ".join(text for text in (self.detail, inner) if text)
            self._line(f"{self.stage_name}: {where}" if where else self.stage_name)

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
        if self.elapsed_s > self.cap_s:
            note = busy_note(self.elapsed_s, time.process_time() - self.cpu_start)
            raise work_clock.WallCapError(
                f"{work_clock.WALL_CAP_NOTE}: make_task ran past {self.cap_s:.1f} s of wall time while "
                f"{self.stage_name} (--time-limit {self.limit_s:g} work s, {self.work_s:.0f} counted){note}"
            )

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
    ends naming the stage. No budget is cut: a planning call answers the same whenever it runs."""
    progress = current()
    try:
        with work_clock.wall_cap(progress.wall_left_s(), "make_task --time-limit"):
            yield
    except Exception:
        progress.check()  # the limit's own error, naming the stage, before the call's
        raise
    progress.check()


def running(progress: Progress):
    """Make ``progress`` the current one, and its heartbeat the hook of every convex
    decomposition inside it (so ``--time-limit`` stops a long one and names the stage);
    returns the token for :func:`finished`."""
    return _CURRENT.set(progress), solids.WAITING_HOOK.set(progress.beat)


def finished(token) -> None:
    """Undo :func:`running`: ``token`` is its (progress, waiting hook) pair of ContextVar tokens."""
    current_token, hook_token = token
    solids.WAITING_HOOK.reset(hook_token)
    _CURRENT.reset(current_token)
