"""A two-handed squeeze in a task: both closed grippers pressing two opposite faces of a part.

task.yaml's ``squeezes`` of a part (docs/task_format.md): each entry names the pad of each hand,
``right`` and ``left``, by its contact point on the face and the face's outward normal (the hand
presses along ``-normal``), optionally the direction the closed fingertips lie along on the face
(tool z), and ``depth_m``, how far each hand is commanded into its face (the arm's position
controller then presses with its stiffness times that depth). Poses and vectors are in the
part frame; units m. How the arms do it: :mod:`pr2_assembly.arm_planning.squeeze_step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.input_limits import short_repr
from pr2_assembly.model.task import check_keys, read_number, read_vector

MAX_DEPTH_M = 0.01  # a press of millimetres; deeper commands the arm through the part
UNIT_TOL = 1e-3  # a written unit vector, rounded to 1e-9, is this close to length 1
OPPOSITE_COS = math.cos(math.radians(3.0))  # the two faces' normals, as flat as a printed part's
SIDES = ("right", "left")
SQUEEZE_KEYS = {"name", "right", "left", "depth_m"}
PAD_KEYS = {"point", "normal", "along"}


@dataclass(frozen=True, eq=False)
class Pad:
    """One hand's pad on a face: ``point`` (3,) the contact centre, ``normal`` (3,) the face's
    outward unit normal, ``along`` (3,) the unit direction across it that the closed fingertips
    lie along (tool z). Part frame, m."""

    point: np.ndarray
    normal: np.ndarray
    along: np.ndarray

    def as_data(self) -> dict:
        return {key: [round(float(v), 9) for v in getattr(self, key)] for key in ("point", "normal", "along")}


@dataclass(frozen=True, eq=False)
class SqueezeHold:
    """Both hands' pads (``right``, ``left``) and the press depth ``depth_m`` (m) of each."""

    name: str
    right: Pad
    left: Pad
    depth_m: float

    def pad(self, side: str) -> Pad:
        return self.right if side == "right" else self.left

    @property
    def width_m(self) -> float:
        """The faces' distance along the squeeze axis (m)."""
        return float((self.right.point - self.left.point) @ self.right.normal)

    def as_data(self) -> dict:
        """The task.yaml entry."""
        return {
            "name": self.name,
            "right": self.right.as_data(),
            "left": self.left.as_data(),
            "depth_m": round(self.depth_m, 9),
        }


def default_along(normal: np.ndarray) -> np.ndarray:
    """The fingertips' direction on a face when none is written: the part frame's z projected
    on the face (its x for a face whose normal is within 26 deg of z)."""
    ref = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    along = ref - (ref @ normal) * normal
    return along / np.linalg.norm(along)


def read_squeezes(value, names: set, file: str, where: str) -> tuple[SqueezeHold, ...]:
    """``squeezes: [{name, right: {point, normal[, along]}, left: {...}, depth_m}]`` of a part
    (``names``: its grasps' names, which a squeeze may not reuse); a one-line TaskFileError
    naming the field otherwise."""
    if not isinstance(value, list):
        raise TaskFileError(file, f"{where}.squeezes", f"expected a list, got {short_repr(value)}")
    holds, seen = [], set(names)
    for index, item in enumerate(value):
        field = f"{where}.squeezes[{index}]"
        check_keys(item, SQUEEZE_KEYS, SQUEEZE_KEYS, file, field)
        name = item["name"]
        if not isinstance(name, str) or not name or " " in name or "/" in name or name in seen:
            raise TaskFileError(file, f"{field}.name", f"expected a new plain name, got {short_repr(name)}")
        seen.add(name)
        field = f"{where}.squeezes[{name}]"
        pads = {side: _pad(item[side], file, f"{field}.{side}") for side in SIDES}
        depth = read_number(item["depth_m"], file, f"{field}.depth_m")
        if depth > MAX_DEPTH_M:
            raise TaskFileError(file, f"{field}.depth_m", f"expected at most {MAX_DEPTH_M} m, got {depth}")
        hold = SqueezeHold(name, pads["right"], pads["left"], depth)
        _check_opposite(hold, file, field)
        holds.append(hold)
    return tuple(holds)


def _pad(item, file: str, field: str) -> Pad:
    check_keys(item, PAD_KEYS, {"point", "normal"}, file, field)
    point = read_vector(item["point"], 3, file, f"{field}.point")
    normal = _unit(item["normal"], file, f"{field}.normal")
    along = _unit(item["along"], file, f"{field}.along") if "along" in item else default_along(normal)
    if abs(along @ normal) > UNIT_TOL:
        raise TaskFileError(
            file, f"{field}.along", f"must lie across the normal, got {short_repr(item['along'])}"
        )
    return Pad(point, normal, along)


def _unit(value, file: str, field: str) -> np.ndarray:
    vector = read_vector(value, 3, file, field)
    if abs(float(np.linalg.norm(vector)) - 1.0) > UNIT_TOL:
        raise TaskFileError(file, field, f"expected a unit vector, got {short_repr(value)}")
    return vector / np.linalg.norm(vector)


def _check_opposite(hold: SqueezeHold, file: str, field: str) -> None:
    """The two faces face away from each other, the right pad's beyond the left's."""
    if hold.right.normal @ hold.left.normal > -OPPOSITE_COS:
        raise TaskFileError(
            file, f"{field}.left.normal", "the two pads' normals must be opposite (within 3 deg)"
        )
    if hold.width_m <= 0.0:
        raise TaskFileError(
            file, f"{field}.left.point", "the pads press apart: each normal must face away from the other pad"
        )
