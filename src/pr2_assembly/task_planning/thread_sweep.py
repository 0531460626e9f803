"""A screwed pair swept along its own axis: the contact model's screw rule (ROS-free; metres).

A part screwed to a partner (``connections: screw`` with a thread) comes out of it along the
thread's axis by a screw motion: it turns at the measured pitch as it goes, so its flanks follow
the partner's. A straight sweep along the axis stands for that motion once the contacts inside
the thread are left out, by the rule the simulator applies (:class:`.connections.ThreadPair`,
:func:`.connections.in_thread`): while the two parts are coaxial, no contact counts for a solid
piece centred in the thread's cylinder (its radius and length plus a margin, carried by the
connection's first part), nor at an exact-surface contact point inside it. At life size a
thread translated without turning meets its flanks (the square table's legs: 4.4 mm deeper
after 14 mm), which the 0.3 mm flank clearance of the kit's real size hid. Contacts outside the
cylinder (a leg's shoulder on the top) still block the wrong way, and the sweeps along every
other direction are blocked by the thread whatever they measure (:mod:`.disassembly`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pr2_assembly.model.connections import ThreadPair, in_thread


@dataclass(frozen=True, eq=False)
class ThreadSweep:
    """A screwed pair while one of its parts moves straight along ``direction`` (3,) from the goals.

    pair : the screw (:class:`.connections.ThreadPair`). first_goal, second_goal : (4, 4) its
    parts' goals. moves_first : whether the moving part is the pair's first part (which carries
    the thread's cylinder).
    """

    pair: ThreadPair
    first_goal: np.ndarray
    second_goal: np.ndarray
    moves_first: bool
    direction: np.ndarray

    def cylinder(self, travel: float):
        """(point (3,), axis (3,)) of the thread in the world after ``travel`` (m), or None once
        the two parts are no longer coaxial."""
        moved = np.eye(4)
        moved[:3, 3] = travel * np.asarray(self.direction, float)
        if self.moves_first:
            return self.pair.cylinder(moved @ self.first_goal, self.second_goal)
        return self.pair.cylinder(self.first_goal, moved @ self.second_goal)

    def inside(self, points, travel: float) -> np.ndarray:
        """(n,) bool: which world ``points`` (n, 3) the rule leaves out after ``travel`` (m)."""
        found = self.cylinder(travel)
        points = np.asarray(points, float).reshape(-1, 3)
        if found is None:
            return np.zeros(len(points), bool)
        return in_thread(points, *found, self.pair.thread)


def piece_centre(item) -> np.ndarray:
    """(3,) world centre of a piece ``item`` = (piece, body pose (4, 4)): a primitive's own
    centre (as the simulator places its geom), a convex or triangle piece's bounding-box centre."""
    piece, pose = item
    world = pose @ piece.pose
    if piece.kind in ("box", "cylinder"):
        return world[:3, 3]
    centre = np.asarray(piece.mesh.bounds, float).mean(axis=0)
    return world[:3, :3] @ centre + world[:3, 3]


@dataclass(frozen=True, eq=False)
class ScrewedBody:
    """One moving piece against the pieces of a screwed partner, the thread's contacts left out.

    moving : the moving (piece, pose) item at the start; body : the partner's items.
    """

    sweep: ThreadSweep
    moving: tuple
    body: list

    @cached_property
    def _centres(self) -> tuple[np.ndarray, np.ndarray]:
        return piece_centre(self.moving), np.array([piece_centre(item) for item in self.body]).reshape(-1, 3)

    def items_at(self, travel: float) -> list:
        """The partner's items that count against the moving piece after ``travel`` (m) along the
        sweep: none when the moving piece's centre lies in the thread, else those whose does not."""
        moving, centres = self._centres
        if self.sweep.inside(moving + travel * np.asarray(self.sweep.direction, float), travel)[0]:
            return []
        return [item for item, out in zip(self.body, ~self.sweep.inside(centres, travel)) if out]
