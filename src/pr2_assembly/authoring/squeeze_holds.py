"""Two-handed squeeze holds (:mod:`pr2_assembly.arm_planning.squeeze`) for make_task's layout.

Only for a part that neither one arm's grasp nor a two-arm pair of pinch grasps holds (a part
wider than the jaws everywhere but where it mates): the plans of every part that has such a
hold stay as they were. A squeeze is a right/left pair of closed-gripper grasps on opposite
faces; it is kept when it carries the part at every orientation of the carry
(:func:`~pr2_assembly.arm_planning.squeeze_carries`), with both hand assignments (the reach
model keeps the one whose right hand presses leftwards from the station it works from).
Best first: the squeeze line nearest the centre of mass.
Poses are 4x4 world arrays; units m.
"""

from __future__ import annotations

import numpy as np

from pr2_assembly.arm_planning import squeeze_carries, squeeze_proposals
from pr2_assembly.authoring.grasp_holds import Hold, carry_rotations
from pr2_assembly.authoring.grasp_reach import SQUEEZE_ACROSS_COS as ACROSS_COS
from pr2_assembly.model import Part
from pr2_assembly.model.ordering import banded

SQUEEZE_MU = 0.7  # the closed fingertips' front on a printed part: the simulator's contact mu
MAX_SQUEEZES = 6  # squeeze holds tried at each pose
OFFSET_BAND_M = 0.01  # squeeze lines this near each other rank alike
_SQUEEZES: dict = {}  # mesh content -> squeezes (identical legs share them)


def squeeze_holds(part: Part, pick: np.ndarray, goal, torso_inv: np.ndarray) -> list[Hold]:
    """Up to :data:`MAX_SQUEEZES` squeeze holds ``(("right", a), ("left", b))`` of the part
    between ``pick`` and ``goal`` (None: at the pick alone), best first."""
    rotations = carry_rotations(pick, goal)
    ends = [pick] if goal is None else [pick, goal]
    ranked = sorted(
        enumerate(_squeezes(part)),
        key=lambda item: (banded(float(np.linalg.norm(item[1].offset)), OFFSET_BAND_M), item[0]),
    )
    holds = []
    for _k, squeeze in ranked:
        if not squeeze_carries(squeeze, part.mass, SQUEEZE_MU, rotations):
            continue
        for right, left in _assignments(squeeze.grasps, ends, torso_inv):
            holds.append(Hold((("right", right), ("left", left)), squeeze=True))
        if len(holds) >= MAX_SQUEEZES:
            break
    return holds[:MAX_SQUEEZES]


def _assignments(grasps, ends, torso_inv: np.ndarray) -> list:
    """The ``(right, left)`` assignments of a squeeze's two grasps to try: the one whose right
    hand presses leftwards (:data:`ACROSS_COS`) from ``torso_inv`` at every pose of ``ends``
    first, then the other. Which one works depends on where the robot stands: the reach model
    keeps only hands that do not cross from the torso it works from
    (:func:`.grasp_reach.uncrossed`)."""
    a, b = grasps
    leftwards = min((torso_inv @ pose @ a.tool_in_part)[1, 0] for pose in ends) >= ACROSS_COS
    return [(a, b), (b, a)] if leftwards else [(b, a), (a, b)]


def _squeezes(part: Part):
    key = (hash(part.mesh), len(part.mesh.vertices), len(part.mesh.faces))
    if key not in _SQUEEZES:
        _SQUEEZES[key] = squeeze_proposals(part.mesh)
    return _SQUEEZES[key]
