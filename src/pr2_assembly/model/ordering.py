"""Sort keys that do not hang on the last bits of a float.

Two CPUs (numpy's AVX-512 or AVX2 loops, another BLAS kernel) give the same geometry to ~1e-15,
but not bit for bit: two legs of a symmetric table get scores that tie in exact arithmetic and
differ in the 16th digit, in one order on one machine and in the other order on another. Every
choice that sorts, takes a minimum or breaks a tie compares these quantised values instead (ints
on a :data:`QUANTUM` grid: 1e-9 m or rad, far below what matters and far above float noise),
and breaks what still ties on a stable key (a name, an index, the pose itself quantised).
"""

from __future__ import annotations

import numpy as np

QUANTUM = 1e-9
"""Grid of the quantised values (m, rad, or a unitless score)."""


def quantised(value, quantum: float = QUANTUM):
    """``value`` on a ``quantum`` grid: an int for a scalar, a tuple of ints for an array.

    Ties are exact ints, so sorting on them keeps the earlier order (Python's sort is stable)
    and ``min``/``max`` take the first of equals, on every machine.
    """
    array = np.asarray(value, dtype=float)
    steps = np.rint(array / quantum).astype(np.int64)
    return int(steps) if steps.ndim == 0 else tuple(steps.ravel().tolist())


def banded(value: float, band: float) -> int:
    """The index of the ``band``-wide band that ``value`` lies in (``value / band`` rounded half up),
    in integers after quantising, so a value at a band's edge falls on the same side everywhere."""
    width = round(band / QUANTUM)
    return (quantised(value) + width // 2) // width


def clean(value: float, digits: int = 9) -> float:
    """``value`` rounded to ``digits`` decimals, without a negative zero (-0.0 reads as 0.0)."""
    return round(float(value), digits) + 0.0
