"""make_task's progress and time limit: one log line per stage, part and placement tier, a
heartbeat at least every :data:`HEARTBEAT_S`, and a :class:`TimeLimitError` naming the stage."""

from __future__ import annotations

import logging
import math
import time
from contextlib import contextmanager
from contextvars import ContextVar

from pr2_assembly.model import solids, work_clock
from pr2_assembly.model.errors import AssemblyError, ErrorCode

LOG = logging.getLogger("pr2_assembly.make_task")
HEARTBEAT_S = 5.0
DEFAULT_TIME_LIMIT_S = 120.0


class TimeLimitError(AssemblyError):
    """make_task ran past its time limit (the message names the stage)."""

    code = ErrorCode.TIMEOUT


class Progress:
    """Wall-clock budget and progress lines of one make_task run (``limit_s`` None: no limit)."""

    def __init__(self, limit_s: float | None = DEFAULT_TIME_LIMIT_S):
        self.limit_s = limit_s
        self.start = self.last = time.perf_counter()
        self.stage_name = "starting"
        self.detail = ""  # the last tick's

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.start

    def budget_s(self) -> float:
        """The wall cap (s) of a planning call inside make_task (:func:`capped`): the time its
        limit leaves, so a loaded machine ends the run at the limit naming the stage, not a call
        with a wrong answer; unbounded (inf) for a make_task without a limit."""
        if self.limit_s is None:
            return math.inf
        return max(self.limit_s - self.elapsed_s, 0.0)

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

    def check(self) -> None:
        """Raise :class:`TimeLimitError` once the limit is spent."""
        if self.limit_s is not None and self.elapsed_s > self.limit_s:
            raise TimeLimitError(
                f"time limit of {self.limit_s:g} s reached while {self.stage_name} "
                f"(--time-limit; {self.elapsed_s:.0f} s)"
            )

    def _line(self, text: str) -> None:
        self.last = time.perf_counter()
        LOG.info("[%5.1f s] %s", self.elapsed_s, text)


_CURRENT: ContextVar[Progress | None] = ContextVar("make_task_progress", default=None)


def current() -> Progress:
    """The running make_task's progress (a limitless one outside make_task)."""
    return _CURRENT.get() or Progress(None)


@contextmanager
def capped():
    """The enclosed planning call, its work budget its own, under a wall cap of the running
    make_task's time left (:meth:`Progress.budget_s`; none outside make_task). The limit is wall
    time, so it cuts no budget (a cut budget would answer differently on a slower machine); when
    the cap passes, make_task ends at its limit naming the stage (:class:`TimeLimitError`)."""
    progress = current()
    try:
        with work_clock.wall_cap(progress.budget_s(), "make_task --time-limit"):
            yield
    except work_clock.WallCapError:
        progress.check()  # the limit's own error, naming the stage
        raise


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
