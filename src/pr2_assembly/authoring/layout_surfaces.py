"""Where a robot that drives lays parts out when the scene has several work surfaces: on any of
them, each part at the free grid point nearest its goal (:func:`nearest_positions`).

A fixed base reaches one table, so its layout walks one surface's grid front row first
(:func:`.task_layout.candidate_positions`). A robot that drives carries every part it lays out
from where it lies to its goal: on a scene whose work table is taken up by the assembly and the
room round it (a row of bookcases, :mod:`pr2_assembly.scenes.bookcase_row`), the free grid
points nearest the front edge were at the table's two ends, and a part for the middle of an
N-bookcase row was carried past N/4 bookcases: drives that sum to ~N^2. Laid at the point of
any surface nearest its goal (a parts table across an aisle, as in a workshop), each part
starts a fixed distance from its slot. Units m; (x, y) world.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.ordering import QUANTUM

DISTANCE_BAND_M = 0.01
"""Grid points whose distance to the goal lies in the same band are equally good; a seeded
shuffle orders them. Finer than the 2 cm grid: with 10 cm bands (those of
:func:`.task_layout.candidate_positions` across y), a part 1.4 m from its goal across an aisle
was laid anywhere within 0.45 m to either side of the nearest point (the distance hardly
changes along the edge there)."""


def grid_points(lower, upper, margin: float, step: float) -> np.ndarray:
    """``(P, 2)`` grid points ``step`` apart of the rectangle ``lower``..``upper`` kept ``margin``
    inside its edges, in x then y (the grid of :func:`.task_layout.candidate_positions`)."""
    xs = np.arange(lower[0] + margin, upper[0] - margin, step)
    ys = np.arange(lower[1] + margin, upper[1] - margin, step)
    return np.column_stack([np.repeat(xs, ys.size), np.tile(ys, xs.size)])


def nearest_positions(surfaces, rng: np.random.Generator, toward, margin: float, step: float):
    """Every surface's grid points nearest ``toward`` (x, y: the part's goal) first.

    Parameters
    ----------
    surfaces : sequence of Surface
        Each with ``lower``, ``upper`` (x, y corners, m).
    rng : numpy Generator
        Orders the points whose distance falls in one :data:`DISTANCE_BAND_M` band.

    Returns
    -------
    (positions (P, 2), owners (P,) int)
        The points and the index in ``surfaces`` of the surface each lies on.
    """
    grids = [grid_points(s.lower, s.upper, margin, step) for s in surfaces]
    points = np.concatenate(grids)
    owners = np.concatenate([np.full(len(g), k) for k, g in enumerate(grids)])
    shuffled = rng.permutation(len(points))
    points, owners = points[shuffled], owners[shuffled]
    distance = np.linalg.norm(points - np.asarray(toward, float)[:2], axis=1)
    order = np.argsort(_bands(distance, DISTANCE_BAND_M), kind="stable")
    return points[order], owners[order]


def _bands(values: np.ndarray, band: float) -> np.ndarray:
    """:func:`pr2_assembly.model.ordering.banded` of every value, in integers (ties exact)."""
    width = round(band / QUANTUM)
    return (np.rint(values / QUANTUM).astype(np.int64) + width // 2) // width


def inside_any(surfaces, lows: np.ndarray, highs: np.ndarray, margin: float) -> np.ndarray:
    """``(P,)`` bool: the rectangle ``lows[p]``..``highs[p]`` (x, y) lies on one of ``surfaces``,
    ``margin`` inside its edges (a footprint across two tables rests on neither)."""
    found = np.zeros(len(lows), dtype=bool)
    for s in surfaces:
        found |= np.all(lows >= s.lower + margin, axis=1) & np.all(highs <= s.upper - margin, axis=1)
    return found


def overlaps(a, b) -> bool:
    """Whether the (x, y) rectangles of surfaces ``a`` and ``b`` overlap (touching: no)."""
    return bool(np.all(np.asarray(a.lower) < b.upper) and np.all(np.asarray(b.lower) < a.upper))
