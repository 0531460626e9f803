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

from pr2_assembly.arm_planning import (
    pad_of,
    squeeze_carries,
    squeeze_depth_m,
    squeeze_force_n,
    squeeze_proposals,
)
from pr2_assembly.authoring.grasp_holds import Hold, carry_rotations
from pr2_assembly.authoring.grasp_reach import SQUEEZE_ACROSS_COS as ACROSS_COS
from pr2_assembly.model import Part, work_clock
from pr2_assembly.model.ordering import banded
from pr2_assembly.model.squeeze_hold import SqueezeHold
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.simulation import ARM_GAINS

SQUEEZE_MU = 0.7  # the closed fingertips' front on a printed part: the simulator's contact mu
MAX_SQUEEZES = 6  # squeeze holds tried at each pose
OFFSET_BAND_M = 0.01  # squeeze lines this near each other rank alike
PARALLEL_COS = float(np.cos(np.radians(3.0)))  # axes this near parallel are one axis for ranking
_SQUEEZES = work_clock.memo("squeeze_holds.squeezes")  # mesh content -> squeezes (identical legs share them)


def squeeze_holds(part: Part, pick: np.ndarray, goal, torso_inv: np.ndarray) -> list[Hold]:
    """Up to :data:`MAX_SQUEEZES` squeeze holds ``(("right", a), ("left", b))`` of the part
    between ``pick`` and ``goal`` (None: at the pick alone), best first."""
    rotations = carry_rotations(pick, goal)
    ends = [pick] if goal is None else [pick, goal]
    holds = []
    for squeeze in _ranked(_squeezes(part), ends):
        if not squeeze_carries(squeeze, part.mass, SQUEEZE_MU, rotations):
            continue
        for right, left in _assignments(squeeze.grasps, ends, torso_inv):
            holds.append(Hold((("right", right), ("left", left)), squeeze=True))
        if len(holds) >= MAX_SQUEEZES:
            break
    return holds[:MAX_SQUEEZES]


def _ranked(squeezes, ends) -> list:
    """``squeezes`` a hand pair can press from the side at every pose of ``ends``, the nearest
    the centre of mass first, but the best of each squeeze axis before a second on any axis.

    A squeeze whose axis lies within 45 deg of the vertical at an end is never kept by the
    reach model (:func:`.grasp_reach.uncrossed`: from an upright torso the right hand presses
    leftwards), so it is dropped. Nearby lines on one axis hold alike where they are reached
    (at the same faces, a few centimetres apart), so a single axis must not fill the
    :data:`MAX_SQUEEZES` tried: a life-size desk leg's squeezes across its x faces were never
    tried, and at the desk's corner near an edge only they are reached."""
    ranked = sorted(
        (
            (banded(float(np.linalg.norm(s.offset)), OFFSET_BAND_M), k, s)
            for k, s in enumerate(squeezes)
            if all(_level(pose, s) for pose in ends)
        ),
        key=lambda item: item[:2],
    )
    firsts, seen = [], []
    for item in ranked:
        axis = _axis(item[2])
        firsts.append((_seen(axis, seen), *item[:2]))
        seen.append(axis)
    order = sorted(range(len(ranked)), key=lambda i: firsts[i])
    return [ranked[i][2] for i in order]


def _level(pose: np.ndarray, squeeze) -> bool:
    """The squeeze's axis at ``pose`` leans at least 45 deg from the vertical (:data:`ACROSS_COS`)."""
    axis = pose[:3, :3] @ squeeze.normals[0]
    return float(np.hypot(axis[0], axis[1])) >= ACROSS_COS


def _axis(squeeze) -> np.ndarray:
    """The squeeze's unit axis in the part frame."""
    axis = np.asarray(squeeze.normals[0], dtype=float)
    return axis / np.linalg.norm(axis)


def _seen(axis: np.ndarray, seen: list) -> bool:
    """``axis`` parallel, either sign, within :data:`PARALLEL_COS` to one already ``seen``
    (compared by angle, not by rounded keys: a key splits axes that lie across its rounding)."""
    return any(abs(float(axis @ other)) >= PARALLEL_COS for other in seen)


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


MAX_SQUEEZES_WRITTEN = 3
DEFAULT_DEPTH_M = 0.002  # when no arm reaches the reference pose: the 1.9 mm measured on a leg
REACH_M = (0.67, 0.2)  # the squeeze this far in front of and below the reference torso (m)


def squeeze_entries(part: Part, holds, goal: np.ndarray) -> list[dict]:
    """task.yaml ``squeezes`` of a part's squeeze holds (the first :data:`MAX_SQUEEZES_WRITTEN`):
    both pads, and the depth each hand presses to (:func:`press_depth_m`, at the goal)."""
    entries = []
    for hold in [h for h in holds if h.squeeze][:MAX_SQUEEZES_WRITTEN]:
        grasps = dict(hold.grasps)
        pads = {side: pad_of(grasps[side]) for side in ("right", "left")}
        depth = press_depth_m(part, grasps, goal)
        entries.append(SqueezeHold(f"s{len(entries)}", pads["right"], pads["left"], depth).as_data())
    return entries


def press_depth_m(part: Part, grasps: dict, pose: np.ndarray) -> float:
    """How far (m) both hands press into their faces so that each makes the force friction
    needs (:func:`~pr2_assembly.arm_planning.squeeze_force_n`): the larger of the two arms'
    :func:`~pr2_assembly.arm_planning.squeeze_depth_m` (the simulator's joint gains), with the
    part at ``pose`` in front of a reference torso (:data:`REACH_M`) that faces the squeeze
    with the right hand pressing leftwards, as the reach model keeps it. The stiffness changes
    little between the stations that reach (1.90 against 1.89 mm on the life-size leg), so one
    reference serves; :data:`DEFAULT_DEPTH_M` where it has no IK (a squeeze along the vertical)."""
    tools = {side: pose @ g.tool_in_part for side, g in grasps.items()}
    left = tools["right"][:3, 0] * [1.0, 1.0, 0.0]
    if np.linalg.norm(left) < 0.5:
        return DEFAULT_DEPTH_M
    torso = np.eye(4)
    torso[:3, 1] = left / np.linalg.norm(left)
    torso[:3, 0] = np.cross(torso[:3, 1], [0.0, 0.0, 1.0])
    torso[:3, 2] = [0.0, 0.0, 1.0]
    middle = (tools["right"][:3, 3] + tools["left"][:3, 3]) / 2
    torso[:3, 3] = middle - REACH_M[0] * torso[:3, 0] + REACH_M[1] * torso[:3, 2]
    force = squeeze_force_n(part.mass, SQUEEZE_MU)
    gains = [p for _joint, p, _d in ARM_GAINS]
    depths = []
    for side, tool in tools.items():
        kin = ArmKinematics(side)
        solved = kin.ik(np.linalg.inv(torso) @ tool, kin.mid)
        if not solved.success:
            return DEFAULT_DEPTH_M
        depths.append(squeeze_depth_m(kin, solved.q, (np.linalg.inv(torso) @ tool)[:3, 0], force, gains))
    return round(max(depths), 6)
