"""Grasps whose fingertips end flush with the part's far face: a short part held against its mate.

A proposal (:func:`.grasps.propose_grasps`) puts the tool point :data:`.grasps.GRASP_DEPTH_M`
inside the face the fingers come over, and the padded fingertips reach
:func:`fingertip_reach` (3.1 cm, closed on 2.75 cm) beyond the tool point: on a part shorter than
4.4 cm along the approach they stick out past its far side. Where the part sits on, or against,
the part it mates with on that side (a nut screwed against a chair's back, 2.75 cm long along
its bolt), no such grasp clears the mate. The flush variant of a proposal slides the tool point back along
the approach until the padded fingertips end :data:`FLUSH_MARGIN_M` short of the part's far
face under both jaws, and is kept when the real pads still press at least
:data:`MIN_PAD_CONTACT_M` of the part at the same jaw width. Nothing here names a model; the
rule measures the part under the jaws with rays. Units m; poses are 4x4 arrays in the part frame.
"""

from __future__ import annotations

from functools import lru_cache

import fcl
import numpy as np

from pr2_assembly.arm_planning.outer_grasps import INSIDE_WALL_M, outermost_hit
from pr2_assembly.robot.link_shapes import gripper_shapes_in_tool

FLUSH_MARGIN_M = 0.001
"""The padded fingertips end this far short of the far face (a touching gripper is a hit)."""
MIN_PAD_CONTACT_M = 0.01
"""The real fingertip pads (4 cm long) must press at least this much of the part along the
approach (half the pad's width across it: a grasp that holds a 3 cm nut by its flats)."""
SAME_WIDTH_M = 0.001
"""The jaws, re-measured at the middle of the pressed span, close this near the proposal's width."""


def fingertip_reach(gap: float, padded: bool) -> tuple[float, float]:
    """(lowest, highest) x (m) of the fingertip boxes in the tool frame (tool x = approach) at
    finger opening ``gap`` (the fingers swing back as they open: 1.3 cm from 2.75 to 9 cm): the
    padded ones (what the planners check) or the real pads (``padded=False``)."""
    return _reach(round(float(gap), 3), padded)


@lru_cache(maxsize=256)
def _reach(gap: float, padded: bool) -> tuple[float, float]:
    boxes = []
    for geometry, pose in gripper_shapes_in_tool(gap, padded=padded):
        if isinstance(geometry, fcl.Box):
            half = np.abs(pose[:3, :3]) @ (np.asarray(geometry.side) / 2)
            boxes.append((pose[0, 3] - half[0], pose[0, 3] + half[0]))
    front = max(high for _low, high in boxes)
    tips = [low for low, high in boxes if high > front - 1e-6]
    return float(min(tips)), float(front)


def flush_variant(mesh, pose: np.ndarray, width: float, widths) -> tuple[np.ndarray, float] | None:
    """The flush variant (tool frame 4x4, jaw width m) of one proposal, or None when its padded
    fingertips do not reach past the part's far face (the proposal clears it already), the part
    under a jaw ends nowhere along the approach, or the pads would press less than
    :data:`MIN_PAD_CONTACT_M` or at another width.

    ``widths``: functions ``(mesh, point, closing) -> width or None`` that measure the jaws (the
    first walls and the outermost faces), tried in turn at the middle of the pressed span.
    """
    approach, closing, point = pose[:3, 0], pose[:3, 1], pose[:3, 3]
    spans = [
        _span(mesh, point + sign * (0.5 * width - INSIDE_WALL_M) * closing, approach) for sign in (1, -1)
    ]
    if any(s is None for s in spans):
        return None
    near, far = max(s[0] for s in spans), min(s[1] for s in spans)  # the part under both jaws
    gap = width  # closed on the part: the fingertips swing furthest forward (2.7 mm more than open)
    _low, padded_front = fingertip_reach(gap, True)
    back = padded_front + FLUSH_MARGIN_M - far
    if back <= 0.0:
        return None
    low, front = fingertip_reach(gap, False)
    pressed = (min(far, front - back), max(near, low - back))  # the real pads' span on the part
    if pressed[0] - pressed[1] < MIN_PAD_CONTACT_M:
        return None
    middle = point + 0.5 * (pressed[0] + pressed[1]) * approach
    if not any(_near(measure(mesh, middle, closing), width) for measure in widths):
        return None
    flush = pose.copy()
    flush[:3, 3] = point - back * approach
    return flush, width


def _span(mesh, jaw: np.ndarray, approach: np.ndarray) -> tuple[float, float] | None:
    """(near, far): where the part ends along ``-approach`` (negative) and ``+approach`` from a
    point inside it at a jaw, or None if a ray leaves nothing."""
    ahead, behind = outermost_hit(mesh, jaw, approach), outermost_hit(mesh, jaw, -approach)
    if ahead is None or behind is None:
        return None
    return -behind[0], ahead[0]


def _near(measured, width: float) -> bool:
    return measured is not None and abs(measured - width) <= SAME_WIDTH_M
