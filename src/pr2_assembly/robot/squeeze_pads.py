"""The closed fingertips as a squeeze pad: where their front is, and the spin friction it holds.

Shared by the squeeze's planning (:mod:`pr2_assembly.arm_planning.squeeze`) and the simulator
(:mod:`pr2_assembly.simulation.sim_squeeze`). Tool frame: x approach, y closing, z along the
pads; units m, N, N m.
"""

from __future__ import annotations

import math
from functools import lru_cache

import fcl
import numpy as np

from pr2_assembly.robot.link_shapes import gripper_shapes_in_tool


@lru_cache(maxsize=1)
def fingertip_front() -> tuple[float, float, float]:
    """(x of the closed fingertips' front in the tool frame, half width along tool y, half
    height along tool z) in m, measured on the simulator's fingertip boxes at gap 0."""
    boxes = []
    for geometry, pose in gripper_shapes_in_tool(0.0, padded=False):
        if isinstance(geometry, fcl.Box):
            half = np.abs(pose[:3, :3]) @ (np.asarray(geometry.side) / 2)
            boxes.append((pose[:3, 3] - half, pose[:3, 3] + half))
    front = max(high[0] for _low, high in boxes)
    tips = [(low, high) for low, high in boxes if high[0] > front - 1e-6]
    low, high = np.min([t[0] for t in tips], axis=0), np.max([t[1] for t in tips], axis=0)
    return float(front), float(high[1] - low[1]) / 2, float(high[2] - low[2]) / 2


def torsion_capacity_nm(force: float, mu: float) -> float:
    """Torque (N m) about the squeeze axis that both fingertip fronts' friction resists: each
    patch ``mu F r``, ``r`` the RMS radius of the 3 x 2 cm front."""
    _front, half_y, half_z = fingertip_front()
    radius = math.sqrt(((2 * half_y) ** 2 + (2 * half_z) ** 2) / 12.0)
    return 2.0 * mu * force * radius
