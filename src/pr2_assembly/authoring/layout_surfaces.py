"""Where a robot that drives lays parts out when the scene has several work surfaces: on any of
them, each part at the free grid point nearest its goal (:func:`nearest_positions`).

A fixed base reaches one table, so its layout walks one surface's grid front row first
(:func:`.task_layout.candidate_positions`). A robot that drives carries every part it lays out
from where it lies to its goal: on a scene whose work table is taken up by the assembly and the
room round it (a row of bookcases, :mod:`pr2_assembly.scenes.bookcase_row`), the free grid
points nearest the front edge were at the table's two ends, and a part for the middle of an
N-bookcase row was carried past N/4 bookcases: drives that sum to ~N^2. Laid at the point of
any surface nearest its goal (a parts table across an aisle, as in a workshop), each part
starts a fixed distance from its slot. Such a part is picked facing one table and placed
facing the other, so the robot turns between the two (:func:`station_turn`): laid turned by that
yaw from its goal's orientation, it is held in the base at the pick as at its goal, and the
place station that keeps it so faces the work table from the aisle (laid as at its goal, that
station stood behind the work table, a held drive round its end). Units m, rad; (x, y) world.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.ordering import QUANTUM, quantised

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


EDGE_YAWS = (0.0, np.pi, np.pi / 2, -np.pi / 2)
"""Yaw (rad) of a station square to a surface's low-x, high-x, low-y and high-y edge, facing the
surface: :class:`.station_reach.StationReach` stands its stations so, and :func:`station_turn`
judges the robot's turn by them."""


def facing_yaw(surface, toward) -> float:
    """Yaw (rad) of a station square to the edge of ``surface`` on the side of ``toward`` (x, y):
    the edge it lies farthest outside of (the first of equals)."""
    x, y = float(toward[0]), float(toward[1])
    outside = (surface.lower[0] - x, x - surface.upper[0], surface.lower[1] - y, y - surface.upper[1])
    side = max(range(4), key=lambda k: quantised(outside[k]))
    return EDGE_YAWS[side]


def station_turn(work, surface, goal_xy) -> float:
    """Yaw (rad) the robot turns from a station square to ``surface``'s edge toward the goal
    ``goal_xy`` (where it picks a part laid there) to one square to the ``work`` surface's edge
    toward ``surface`` (where it places it): a part laid turned by it about world z from its
    goal's orientation is held in the base at the pick as at its goal."""
    centre = (np.asarray(surface.lower, float) + np.asarray(surface.upper, float)) / 2
    return facing_yaw(surface, goal_xy) - facing_yaw(work, centre)
