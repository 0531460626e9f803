"""Readers of single Motion Strategy Library (MSL, LaValle) files; every error names the file.

MSL writes meshes as one triangle a line, ``(x,y,z) (x,y,z) (x,y,z)``, and vectors as a count
followed by that many numbers (``6 x y z alpha beta gamma`` for a 3D rigid body state), in the
problem's own units. Scalars (``PlannerDeltaT``) are one number. The class of the problem is
the *name* of an (empty) file: ``Model3DRigid``, ``GeomPQP3DRigid`` and so on.
"""

from __future__ import annotations

import logging
import math
import re
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.input_limits import (
    MAX_FILE_BYTES,
    MAX_MSL_COORDINATE,
    check_lengths,
    check_pose_vector,
    check_vertices,
)
from pr2_assembly.model.task import check_mesh

_LOG = logging.getLogger(__name__)
_TRIANGLE = re.compile(r"\(([^)]*)\)")

RIGID_MODELS = ("Model3DRigid", "Model3DRigidMulti")
"""MSL models this package plans: free-flying 3D rigid bodies (one, or several as Robot<k>)."""
RIGID_GEOMS = ("GeomPQP3DRigid", "GeomPQP3DRigidMulti")  # what those models use (never checked)
NOT_A_MODEL = ("ModelDeltaT",)  # an MSL parameter file (integration step), not a model class
POSE_LENGTH = 6


def read_triangles(path: Path) -> trimesh.Trimesh:
    """Parse an MSL triangle file into a mesh (duplicate vertices merged)."""
    triangles = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        points = _TRIANGLE.findall(line)
        try:
            triangle = [[float(c) for c in p.replace(",", " ").split()] for p in points]
        except ValueError:
            triangle = []
        if len(triangle) != 3 or any(len(p) != 3 for p in triangle):
            raise TaskFileError(
                path.name, f"line {number}", "expected '(x,y,z) (x,y,z) (x,y,z)'", ErrorCode.INVALID_MESH
            )
        triangles.append(triangle)
    if not triangles:
        raise TaskFileError(path.name, "triangles", "empty mesh (no triangles)", ErrorCode.INVALID_MESH)
    vertices = np.asarray(triangles, dtype=float).reshape(-1, 3)
    check_vertices(vertices, path.name, "triangles", MAX_MSL_COORDINATE)  # before trimesh drops NaNs
    faces = np.arange(len(vertices)).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=True)
    return check_mesh(mesh, path.name, "triangles", MAX_MSL_COORDINATE)


def read_msl_vector(path: Path, min_length: int) -> np.ndarray:
    """An MSL vector file: ``n v_1 ... v_n`` with ``n >= min_length``, all finite."""
    tokens = read_text(path).split()
    shape = f"expected a count then that many numbers (at least {min_length})"
    try:
        count = int(tokens[0])
        values = np.array([float(t) for t in tokens[1:]])
    except (IndexError, ValueError):
        raise TaskFileError(path.name, "vector", f"{shape}, got {' '.join(tokens)[:60]!r}") from None
    if count != len(values) or count < min_length:
        raise TaskFileError(path.name, "vector", f"{shape}, got {' '.join(tokens)[:60]!r}")
    if not np.all(np.isfinite(values)):
        raise TaskFileError(path.name, "vector", "NaN or inf", ErrorCode.INVALID_POSE)
    check_lengths(values, path.name, "vector", MAX_MSL_COORDINATE)
    return values


def read_state(path: Path) -> np.ndarray:
    """A 3D rigid-body state ``x y z alpha beta gamma`` (6,) from an MSL state file.

    Dynamic models write longer states (velocities after the pose): those are cut to the pose
    with a warning, so that a folder shared with a dynamic model still plans its geometry.
    """
    values = read_msl_vector(path, POSE_LENGTH)
    if len(values) > POSE_LENGTH:
        _LOG.warning("%s: %d numbers; using the pose (the first 6)", path.name, len(values))
    check_pose_vector(values[:POSE_LENGTH], path.name, "vector", MAX_MSL_COORDINATE)
    return values[:POSE_LENGTH]


def read_states(path: Path, bodies: int) -> list[np.ndarray]:
    """``bodies`` poses (6,) from one MSL state file of ``6 * bodies`` numbers (Model3DRigidMulti)."""
    values = read_msl_vector(path, POSE_LENGTH * bodies)
    if len(values) != POSE_LENGTH * bodies:
        wanted = f"expected {POSE_LENGTH * bodies} numbers ({bodies} bodies), got {len(values)}"
        raise TaskFileError(path.name, "vector", wanted)
    poses = [values[k : k + POSE_LENGTH] for k in range(0, len(values), POSE_LENGTH)]
    for pose in poses:
        check_pose_vector(pose, path.name, "vector", MAX_MSL_COORDINATE)
    return poses


def read_scalar(path: Path) -> float:
    """A positive finite number (``PlannerDeltaT``)."""
    text = read_text(path).split()
    try:
        value = float(text[0]) if len(text) == 1 else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise TaskFileError(path.name, "value", f"expected one positive number, got {' '.join(text)[:40]!r}")
    check_lengths(np.array([value]), path.name, "value", MAX_MSL_COORDINATE)
    return value


def read_text(path: Path) -> str:
    """The text of an MSL file, at most :data:`MAX_FILE_BYTES` of UTF-8, else one line."""
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise TaskFileError(path.name, None, f"{size:,} bytes, more than the limit of {MAX_FILE_BYTES:,}")
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaskFileError(path.name, None, f"not a text file ({exc.reason} at byte {exc.start})") from None


def read_bounds(root: Path, lower: str, upper: str) -> tuple[np.ndarray, np.ndarray] | None:
    """Translation bounds (3,), (3,) from a lower/upper pair of MSL vector files, or None.

    State bounds carry the angles after the translation (3D rigid) and, for several bodies,
    one block of 6 per body: the translation bounds are the union over the bodies.
    """
    if not (root / lower).is_file() and not (root / upper).is_file():
        return None
    for name in (lower, upper):
        if not (root / name).is_file():
            other = upper if name == lower else lower
            raise TaskFileError(name, None, f"file not found (given {other})", ErrorCode.FILE_NOT_FOUND)
    low, high = (_translations(read_msl_vector(root / n, 3)) for n in (lower, upper))
    low, high = low.min(axis=0), high.max(axis=0)
    if np.any(high <= low):
        raise TaskFileError(upper, "vector", f"must exceed {lower} in x, y and z")
    return low, high


def _translations(values: np.ndarray) -> np.ndarray:
    if len(values) % POSE_LENGTH == 0:
        return values.reshape(-1, POSE_LENGTH)[:, :3]
    return values[:3].reshape(1, 3)


def _is_index(token: str) -> bool:
    """ASCII digits only (``str.isdigit`` also takes '²', which ``int`` refuses), at most 9."""
    return token.isascii() and token.isdigit() and len(token) <= 9


def read_count(path: Path) -> int:
    """A positive integer (``NumBodies``)."""
    text = read_text(path).split()
    if len(text) != 1 or not _is_index(text[0]) or int(text[0]) < 1:
        raise TaskFileError(path.name, "value", f"expected one positive integer, got {' '.join(text)[:40]!r}")
    return int(text[0])


def read_collision_pairs(path: Path, bodies: int) -> frozenset[tuple[int, int]]:
    """Body index pairs (0-based, ``i < j``) of an MSL ``CollisionPairs`` file.

    MSL reads it as a list of MSL vectors (``2 i j`` each, any whitespace) and checks exactly
    those body pairs against each other; every body is checked against ``Obst`` anyway.
    """
    tokens, pairs, k = read_text(path).split(), set(), 0
    while k < len(tokens):
        block = tokens[k : k + 3]
        if len(block) != 3 or block[0] != "2" or not all(_is_index(t) for t in block[1:]):
            raise TaskFileError(
                path.name, f"pair {len(pairs) + 1}", f"expected '2 i j', got {' '.join(block)!r}"
            )
        i, j = int(block[1]), int(block[2])
        if i == j or max(i, j) >= bodies:
            raise TaskFileError(
                path.name, f"pair {len(pairs) + 1}", f"bodies {i} and {j}: expected two of 0..{bodies - 1}"
            )
        pairs.add((min(i, j), max(i, j)))
        k += 3
    return frozenset(pairs)


def model_class(root: Path) -> str | None:
    """The folder's MSL model class (None without a ``Model*`` class file); refuses the others.

    Only the model class decides (MSL builds the geometry the model asks for): a 2D model, a
    car, dynamics or a kinematic chain/tree is refused in one line naming it. ``ModelDeltaT``
    is a parameter, not a class; ``Geom*`` files (the geometry class, ``GeomDim``) are read by
    the model's geometry and never refuse a folder.
    """
    found = sorted(p.name for p in root.glob("Model*") if p.is_file() and p.name not in NOT_A_MODEL)
    for name in found:
        if name not in RIGID_MODELS:
            raise TaskFileError(
                name,
                None,
                f"MSL model {name} is {_kind(name)}, not a 3D rigid body"
                f" (planned: {', '.join(RIGID_MODELS)})",
            )
    if len(found) > 1:
        raise TaskFileError(found[1], None, f"two MSL model classes ({', '.join(found)}); keep one")
    return found[0] if found else None


def _kind(name: str) -> str:
    for words, kind in (
        (("Chain", "Tree"), "a kinematic chain"),
        (("Car", "Dyn", "Acc", "Force", "Pend", "Lunar", "Satellite"), "a dynamic or car model"),
        (("2D", "1D", "Linear", "Nintegrator"), "a 2D or point model"),
    ):
        if any(w in name for w in words):
            return kind
    return "another model"
