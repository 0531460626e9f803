"""The paper's inner test: a part's lowest corner and whether other parts flank it (ROS-free; m).

A part is *inner* (built after the frame) when nothing lies directly under its lowest corner and
pieces of other parts flank it on both sides along x or y (:mod:`.task_planner`).
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.model.geometry import transform_points
from pr2_assembly.task_planning.boxes import Boxes

ABOVE_GAP_M = 5e-3  # "directly above" (paper's inner test): a top this far under the lowest corner
BESIDE_GAP_M = 5e-3  # "between parts": flanking pieces this far away
_TOL = 5e-4


def lowest_corner(part) -> np.ndarray:
    """(3,) lowest vertex of ``part`` at its goal (m); ties: smallest x, then smallest y."""
    vertices = np.round(transform_points(part.goal, np.asarray(part.mesh.vertices)), 9)
    low = vertices[vertices[:, 2] <= vertices[:, 2].min() + 1e-6]
    return low[np.lexsort((low[:, 1], low[:, 0]))[0]]


def directly_above(corner: np.ndarray, boxes: Boxes, name: str) -> bool:
    """True when a piece of another body has its top within ``ABOVE_GAP_M`` under ``corner``."""
    inside = np.all((boxes.lo[:, :2] - _TOL <= corner[:2]) & (corner[:2] <= boxes.hi[:, :2] + _TOL), axis=1)
    close = (boxes.hi[:, 2] >= corner[2] - ABOVE_GAP_M) & (boxes.hi[:, 2] <= corner[2] + _TOL)
    return bool(np.any(inside & close & (boxes.owner != name)))


def between_parts(part: Boxes, others: Boxes) -> bool:
    """True when pieces of ``others`` flank ``part`` within ``BESIDE_GAP_M`` both ways along x or y."""
    lo, hi = part.bounds()
    for axis, cross in ((0, 1), (1, 0)):
        facing = np.ones(len(others.lo), bool)
        for k in (cross, 2):
            facing &= (others.lo[:, k] < hi[k] - _TOL) & (others.hi[:, k] > lo[k] + _TOL)
        below = (
            facing & (others.hi[:, axis] <= lo[axis] + _TOL) & (others.hi[:, axis] >= lo[axis] - BESIDE_GAP_M)
        )
        above = (
            facing & (others.lo[:, axis] >= hi[axis] - _TOL) & (others.lo[:, axis] <= hi[axis] + BESIDE_GAP_M)
        )
        if below.any() and above.any():
            return True
    return False
