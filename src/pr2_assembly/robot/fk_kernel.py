"""Forward kinematics of a kinematic tree in one compiled call (numba).

The arm collision check places every link of an arm for each configuration it tests (tens of
thousands a plan); the numpy version built and multiplied 16 small matrices in Python, about a
third of a check. Joints are given parent-first as arrays, so one loop fills every link pose.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FIXED, REVOLUTE, PRISMATIC = 0, 1, 2
"""Joint kind codes of :func:`tree_poses`."""


@njit(cache=True)
def tree_poses(parents, origins, axes, kinds, values):
    """Child-link poses (J, 4, 4) of joints in parent-first order.

    Parameters
    ----------
    parents : (J,) int64 ndarray
        Index of the joint whose child is this joint's parent link, -1 for the tree's root.
    origins : (J, 4, 4) ndarray
        Joint origins in the parent link.
    axes : (J, 3) ndarray
        Unit joint axes.
    kinds : (J,) int64 ndarray
        :data:`FIXED`, :data:`REVOLUTE` (also continuous) or :data:`PRISMATIC`.
    values : (J,) ndarray
        Joint values (rad or m); ignored for fixed joints.
    """
    count = parents.shape[0]
    out = np.empty((count, 4, 4))
    motion = np.eye(4)
    for j in range(count):
        x, y, z = axes[j, 0], axes[j, 1], axes[j, 2]
        for r in range(4):
            for c in range(4):
                motion[r, c] = 1.0 if r == c else 0.0
        if kinds[j] == REVOLUTE:
            cv, sv = np.cos(values[j]), np.sin(values[j])
            t = 1.0 - cv
            motion[0, 0], motion[0, 1], motion[0, 2] = cv + t * x * x, t * x * y - sv * z, t * x * z + sv * y
            motion[1, 0], motion[1, 1], motion[1, 2] = t * x * y + sv * z, cv + t * y * y, t * y * z - sv * x
            motion[2, 0], motion[2, 1], motion[2, 2] = t * x * z - sv * y, t * y * z + sv * x, cv + t * z * z
        elif kinds[j] == PRISMATIC:
            motion[0, 3], motion[1, 3], motion[2, 3] = values[j] * x, values[j] * y, values[j] * z
        local = origins[j] @ motion
        if parents[j] < 0:
            out[j] = local
        else:
            out[j] = out[parents[j]] @ local
    return out
