"""Held drives of a pick, drive, place search: their failure budgets and the failures remembered.

Used by :mod:`.carry` (moved out of it whole). Units m, rad.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.base_planning.step_reach import station_key

PICK_DRIVE_FAILURES = 3
"""Failed held drives from one pick station before the next pick station is tried: each spends
the whole OMPL budget, and when drives to three place stations fail the pick is the trap (the
32-part table of ``bench scale``: 117 drives, 580 s, from one pick the part hemmed in there)."""
STEP_DRIVE_FAILURES = 12
"""Failed held drives of one step before the step fails (its search then ends within twelve OMPL
budgets instead of growing with the pick stations times :data:`.carry.PLACE_TRIES`)."""
HELD_KEY_DECIMALS = 6
"""Decimals (m, rad) of a held part's arms, grasps and pose in the base in a remembered drive's key."""


class DriveBudget:
    """``drive`` counting its failures: ``limit`` (:data:`STEP_DRIVE_FAILURES`) for the step, and
    :meth:`from_pick`, the drives from one pick station, :attr:`exhausted` after
    :data:`PICK_DRIVE_FAILURES` failures there (or the step's)."""

    def __init__(self, drive, limit: int = STEP_DRIVE_FAILURES):
        self.drive, self.limit, self.failed, self._at_pick = drive, limit, 0, 0

    @property
    def exhausted(self) -> bool:
        return self._at_pick >= PICK_DRIVE_FAILURES or self.failed >= self.limit

    def from_pick(self) -> DriveBudget:
        self._at_pick = 0
        return self

    def __call__(self, held, start, goal):
        found = self.drive(held, start, goal)
        if found is None:
            self._at_pick, self.failed = self._at_pick + 1, self.failed + 1
        return found


class RememberedDrive:
    """``drive`` whose failures are remembered (a second round of :func:`choose_handoff` asks
    them again: the same held part, stations and seed). A drive depends on both stations and on
    the whole held part (:func:`held_key`: its carrier, arms, grasps and pose in the base)."""

    def __init__(self, drive):
        self.drive, self.failed = drive, set()

    def __call__(self, held, start, goal):
        key = (station_key(start), station_key(goal), held_key(held))
        if key in self.failed:
            return None
        found = self.drive(held, start, goal)
        if found is None:
            self.failed.add(key)
        return found


def held_key(held) -> tuple:
    """What a held drive depends on besides its stations: the carrier, the arms' joints, the
    grasps and the part's pose in the base (rounded, sorted by side)."""

    def rounded(values) -> bytes:
        return (np.round(np.asarray(values, dtype=float), HELD_KEY_DECIMALS) + 0.0).tobytes()

    arms = tuple((side, rounded(q)) for side, q in sorted(held.arms.items()))
    grasps = tuple(
        (side, g.name, rounded(g.tool_in_part), round(float(g.width), HELD_KEY_DECIMALS) + 0.0)
        for side, g in sorted(held.grasps.items())
    )
    return held.label, arms, grasps, rounded(held.part_in_base)
