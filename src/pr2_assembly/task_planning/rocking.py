"""Does a leaning group rock over when a part lands on it? (A proposal: no planner calls it yet.)

The standing rule (:mod:`.standing`) asks whether a group's centre of mass lies over where it
touches the table; it does not see how the group gets there. A group that leans on supports
a gap above the table (the support rule counts a part ``support.CONTACT_GAP_M`` above the table
as resting on it) tilts onto them until they touch: the chair on its front, seat and legs, leans
1.4 deg onto the legs' fronts 1.5 mm above the table. When the next part moves the centre of
mass back over the strip, the group falls back level when the hand lets go and its centre of
mass drops (:func:`lean_drop_m`); it rocks over the strip's other edge when that drop is more
than the rise it takes to tip over that edge (:func:`tip_barrier_m`). The test counts no loss
at the impact (a rocking block keeps most of its turn at a slender base), so it is safe.
Lengths in metres, angles in radians.
"""

from __future__ import annotations

import math


def lean_angle_rad(gap_m: float, reach_m: float) -> float:
    """How far a group tilts about its contact edge onto a support ``gap_m`` above the table,
    ``reach_m`` beyond that edge."""
    return math.atan2(gap_m, reach_m)


def lean_drop_m(to_lean_edge_m: float, height_m: float, lean_rad: float) -> float:
    """How far the centre of mass drops when the group falls back level from ``lean_rad``
    about the edge it leans on, the centre ``to_lean_edge_m`` in from that edge and
    ``height_m`` above the table (level)."""
    return to_lean_edge_m * math.sin(lean_rad) + height_m * math.cos(lean_rad) - height_m


def tip_barrier_m(inside_m: float, height_m: float) -> float:
    """How far the centre of mass rises before the group tips over an edge it lies
    ``inside_m`` inside of, ``height_m`` above the table."""
    return math.hypot(inside_m, height_m) - height_m


def rocks_over(inside_m: float, to_lean_edge_m: float, height_m: float, lean_rad: float) -> bool:
    """True when falling back level from ``lean_rad`` tips the group over the other edge."""
    return lean_drop_m(to_lean_edge_m, height_m, lean_rad) > tip_barrier_m(inside_m, height_m)


def needed_inside_m(to_lean_edge_m: float, height_m: float, lean_rad: float) -> float:
    """How far inside the other edge the centre of mass must lie not to rock over it."""
    drop = max(0.0, lean_drop_m(to_lean_edge_m, height_m, lean_rad))
    return math.sqrt((height_m + drop) ** 2 - height_m**2)
