"""ODE worlds and spaces outlive their bodies, joints and geoms, also when the garbage collector
frees a simulation.

A :class:`Simulation` lies in reference cycles (its sleep and drive helpers point back at it),
so the cyclic collector frees it, and it breaks a cycle by clearing references in any order,
PyODE's body -> world and geom -> space references too. A world destroyed that way before its
bodies (``dWorldDestroy`` frees them) leaves their destructors freed memory: a segfault in
``dBodyDestroy``, seen in the unit suite when the collector ran in the middle of a later test.
So every world, space and contact group is kept here, and let go only once nothing else refers
to it (its bodies, joints and geoms are gone), checked after each collection and on each reset.
"""

from __future__ import annotations

import gc
import sys

_KEPT: list[tuple] = []
"""(world, space, contact group) of every simulation build whose ODE objects may still live."""


def keep(world, space, contacts) -> None:
    """Hold one build's ODE containers until nothing else refers to them."""
    release()
    _KEPT.append((world, space, contacts))


def release() -> None:
    """Let go of the containers no body, joint, geom or simulation refers to any more."""
    # two references, the tuple's and getrefcount's argument: nobody else's
    _KEPT[:] = [kept for kept in _KEPT if any(sys.getrefcount(kept[i]) > 2 for i in range(len(kept)))]


def _after_collection(phase: str, _info: dict) -> None:
    if phase == "stop":  # the cycles are cleared: their bodies and geoms are gone
        release()


gc.callbacks.append(_after_collection)
