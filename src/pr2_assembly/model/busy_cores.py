"""Wall-clock caps on shared cores: did a call run out of the machine, or of its work?

The planners' budgets are work (:mod:`pr2_assembly.model.work_clock`), the same on any machine;
wall time only caps a call from outside. On cores shared with other work a cap can pass while
this process got only a fraction of it (on the bench machine, 2 cores shared by several
sessions, 8 s of wall time came with 1.5 to 3 s of CPU). Such a failure is the machine's load,
not the problem's difficulty, so the cap's message says so (:func:`busy_note`), and a reader
(and the bench's failure count) can tell the two apart.
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass

BUSY_SHARE = 0.6
"""Below this share of the wall time spent on this process's CPU, the cores were busy."""


def busy_note(wall_s: float, cpu_s: float) -> str:
    """'' when this process had the CPU for most of ``wall_s`` (s), else a parenthesis saying how
    much it had (``cpu_s``, s of process CPU time) and that the cores were busy."""
    if wall_s <= 0.0 or cpu_s >= BUSY_SHARE * wall_s:
        return ""
    return f" (busy cores: this process had {cpu_s:.1f} s of CPU in those {wall_s:.1f} s)"


def children_cpu_s() -> float:
    """User plus system CPU seconds of this process's finished children (CoACD runs in a forked
    child, which ``time.process_time`` leaves out)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True)
class Stopwatch:
    """Wall (``time.perf_counter``), process CPU (``time.process_time``) and children's CPU
    (:func:`children_cpu_s`) time at a start."""

    wall: float
    cpu: float
    children: float = 0.0

    @classmethod
    def start(cls) -> Stopwatch:
        return cls(time.perf_counter(), time.process_time(), children_cpu_s())

    def elapsed(self) -> tuple[float, float]:
        """``(wall_s, cpu_s)`` since the start; ``cpu_s``: this process's and its finished
        children's, the work done for it wherever it ran."""
        cpu = time.process_time() - self.cpu + children_cpu_s() - self.children
        return time.perf_counter() - self.wall, cpu

    def busy_note(self) -> str:
        """:func:`busy_note` of the time since the start (this process's CPU only: a budget runs in
        the process)."""
        return busy_note(time.perf_counter() - self.wall, time.process_time() - self.cpu)
