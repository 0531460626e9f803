"""Ctrl-C and SIGTERM while a sweep runs: stop it, and make sure the stop is not lost.

Python raises a signal's KeyboardInterrupt wherever the main thread is. Raised in code called
from C without a way back (a gc callback such as ``simulation.sim_lifetime``'s, a finalizer, a
PyODE or FCL callback), it is printed and dropped, and the run goes on: a real bench all
stopped by SIGTERM finished its sweep that way. So the handler also remembers the request
(:data:`STOP`): :func:`stop_point`, a run's progress callback, raises it again at the next
stage or step, and :func:`.sweep.run_sweep` checks it after each run. A run during which a
stop was asked is not saved, because code may have caught the interrupt and made a failure
of it. The request lasts as long as the sweep: :func:`stopping` clears it when the sweep
ends, so a later :func:`stop_point` in the same process (another sweep, a later test) runs on.
"""

from __future__ import annotations

import contextlib
import signal
import threading


class Stopped(KeyboardInterrupt):
    """A sweep stopped: ``str(error)`` is the one line that says what it saved and how to run
    the rest, ``signum`` the signal that stopped it (SIGINT also for a KeyboardInterrupt raised
    by code). The command exits ``128 + signum``, as a shell reports a process the signal ended."""

    def __init__(self, line: str, signum: int = signal.SIGINT):
        super().__init__(line)
        self.signum = int(signum)


class _Stop:
    """The handler of SIGINT and SIGTERM during a sweep: raises KeyboardInterrupt, as Python's
    own SIGINT handler, and remembers that a stop was asked, and by which signal."""

    def __init__(self):
        self.requested = False
        self.signum = signal.SIGINT

    def __call__(self, signum, _frame):
        self.requested, self.signum = True, signum
        raise KeyboardInterrupt(f"signal {signum}")

    def clear(self) -> None:
        self.requested, self.signum = False, signal.SIGINT


STOP = _Stop()


def stop_point(_message: str = "") -> None:
    """A run's progress callback: raise the stop again if one was asked (a no-op in a worker
    process, which never gets the signals: :func:`.sweep.one_thread_worker`)."""
    if STOP.requested:
        raise KeyboardInterrupt("stop asked during the run")


@contextlib.contextmanager
def stopping():
    """Install :data:`STOP` for SIGINT and SIGTERM meanwhile, where the default handlers are
    set (a background job's ignored SIGINT stays ignored, an application's own handler
    stays); signals reach the main thread only. Yields :data:`STOP`, cleared, and clears it
    again at the end (a stop asked is the sweep's, not the rest of the process's)."""
    STOP.clear()
    if threading.current_thread() is not threading.main_thread():
        try:
            yield STOP
        finally:
            STOP.clear()
        return
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    before = {signum: signal.getsignal(signum) for signum in defaults}
    mine = [signum for signum, default in defaults.items() if before[signum] is default]
    for signum in mine:
        signal.signal(signum, STOP)
    try:
        yield STOP
    finally:
        for signum in mine:
            signal.signal(signum, before[signum])
        STOP.clear()
