"""Where the assembled model's centre may go on the work surface: a grid, then around its best
point (the placement search, :mod:`.assembly_placement`, tries them in this order).

The grid's points are :data:`ASSEMBLY_STEP_M` apart, anchored at the surface's near edge plus
half the assembly's footprint, so how near a row comes to an edge depends on the footprint's
size: the FurnitureBench cabinet's front row stands 20 mm inside the table's edge. Where one
part's goals pull the assembly towards an edge and another's push it back, what works may lie
between two grid points: at the cabinet's front row its doors have a release and a push, and its
top, whose fingers need a release 30.0 mm short, would be let go with its centre of mass 4.8 mm
inside the table's edge (0.2 mm short of the release support's margin); 2 mm farther back both
work. So when no grid point works, the points around the best one (where the most parts were
reached) are tried :data:`FINE_STEP_M` apart along x and along y, nearest first, up to
:data:`FINE_REACH_M` either way (at most 16; less than the grid's step, so short of the next grid
point where there is one: at an edge row, the points towards the edge are off the grid, and
those past the surface's margin are dropped). A model that a grid point places never gets here
(the placement search's last pass alone tries them). Units m; surface x, y.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.authoring.task_layout import Surface, footprint
from pr2_assembly.model.ordering import quantised

ASSEMBLY_STEP_M = 0.02
ASSEMBLY_OFFSETS_Y = (0.0, -0.04, 0.04, -0.08, 0.08)
FINE_STEP_M = 0.002
FINE_REACH_M = 0.008  # short of the grid's next points (ASSEMBLY_STEP_M in x; y's 4 cm offsets)


def half_extent(sources, goals: dict) -> np.ndarray:
    """Half the assembly's footprint (x, y) with its parts at ``goals`` (name -> 4x4)."""
    corners = [footprint(s.mesh, goals[s.name]) for s in sources]
    return (np.max([c[1] for c in corners], axis=0) - np.min([c[0] for c in corners], axis=0)) / 2


def grid_positions(half: np.ndarray, surface: Surface, middle) -> list[tuple[float, float]]:
    """Grid centres where an assembly of footprint half-extent ``half`` fits on the surface, x
    nearest ``middle`` first (the fixed arm's middle reach, 0.6 m ahead; the surface's centre for
    a robot that drives)."""
    xs = np.arange(surface.lower[0] + half[0], surface.upper[0] - half[0], ASSEMBLY_STEP_M)
    xs = sorted(xs, key=lambda x: quantised(abs(x - middle[0])))  # equally near: the lower x first
    found = []
    for x in xs:
        for y in (middle[1] + dy for dy in ASSEMBLY_OFFSETS_Y):
            if surface.holds(np.array([x, y]) - half, np.array([x, y]) + half):
                found.append((float(x), y))
    return found


def around(xy, half: np.ndarray, surface: Surface) -> list[tuple[float, float]]:
    """Centres :data:`FINE_STEP_M` apart around ``xy`` (not it) where the assembly fits: along x,
    then along y, nearest first (x before y, the lower coordinate first, at equal distance)."""
    steps = round(FINE_REACH_M / FINE_STEP_M)
    found = []
    for k in range(1, steps + 1):
        for axis in (0, 1):
            for sign in (-1.0, 1.0):
                centre = np.array(xy, dtype=float)
                centre[axis] += sign * k * FINE_STEP_M
                if surface.holds(centre - half, centre + half):
                    found.append((float(centre[0]), float(centre[1])))
    return found
