"""Stated limits on what a task folder may hold, checked before the costly readers run.

A careless or hostile file must end in one line, not in a segfault (FCL on a pose of 1e308), a
hang (a triangle soup), or gigabytes of memory (a million-triangle ASCII STL parsed whole):

- every length (positions, bounds, heights, mesh vertices) is finite and within
  :data:`MAX_LENGTH_M` of the origin, every angle within :data:`MAX_ANGLE_RAD`;
- names and file names hold no control characters (a NUL byte, a newline);
- a mesh file is no larger than its triangle limit needs (:func:`mesh_bytes_limit`), and its
  triangles are counted from its header or by streaming through it before trimesh parses it;
- a mesh whose triangles mostly share no edge with another is a triangle soup, not a surface.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from pr2_assembly.model.errors import ErrorCode, TaskFileError

MAX_LENGTH_M = 1000.0  # 1 km: any position, bound or vertex of a task.yaml folder
MAX_MSL_COORDINATE = 1e6  # MSL problems have no unit; FCL and OMPL stay exact far beyond this
MAX_ANGLE_RAD = 4.0 * math.pi  # a pose angle; larger ones are typos (or 1e308)
MAX_NUMBER = 1e6  # any other number (mass kg, density kg/m^3, a width)
MAX_FILE_BYTES = 64 << 20  # a text file of MSL triangles or vectors (64 MiB, ~250,000 triangles)
BYTES_PER_TRIANGLE = 1024  # a text mesh format needs at most ~250 bytes a triangle
SOUP_MIN_TRIANGLES = 64  # below this a few loose triangles are allowed (a test fixture)
SOUP_FRACTION = 0.5  # more loose triangles than this fraction: a soup
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")
_CHUNK = 1 << 20


def short_repr(value, quote: bool = True) -> str:
    """``repr(value)`` cut to 60 characters (a value may be huge); a plain string unquoted
    when ``quote`` is False and it holds no control character."""
    try:
        text = value if not quote and isinstance(value, str) and not _CONTROL.search(value) else repr(value)
    except ValueError:  # an integer of more than 4,300 digits has no repr
        text = f"<{type(value).__name__} too large to print>"
    return text if len(text) <= 60 else f"{text[:57]}..."


def check_text(value: str, file: str, field_name: str) -> str:
    """``value`` if it holds no control character (NUL, newline, escape), else one line."""
    match = _CONTROL.search(value)
    if match:
        problem = f"control character {match.group()!r} in {value[:60]!r}"
        raise TaskFileError(file, field_name, problem)
    return value


def check_lengths(values: np.ndarray, file: str, field_name: str, limit: float = MAX_LENGTH_M) -> None:
    """Refuse any entry of ``values`` farther than ``limit`` from 0 (values already finite)."""
    worst = float(np.max(np.abs(values), initial=0.0))
    if worst > limit:
        problem = f"{worst:.6g} is beyond the limit of {limit:g}"
        raise TaskFileError(file, field_name, problem, ErrorCode.INVALID_POSE)


def check_pose_vector(vec: np.ndarray, file: str, field_name: str, limit: float = MAX_LENGTH_M) -> None:
    """``[x, y, z, alpha, beta, gamma]``: positions within ``limit`` (1 km), angles within 4 pi rad."""
    check_lengths(vec[:3], file, field_name, limit)
    worst = float(np.max(np.abs(vec[3:])))
    if worst > MAX_ANGLE_RAD:
        problem = f"angle {worst:.6g} rad is beyond the limit of {MAX_ANGLE_RAD:.4f} rad (4 pi)"
        raise TaskFileError(file, field_name, problem, ErrorCode.INVALID_POSE)


def check_vertices(vertices: np.ndarray, file: str, field_name: str, limit: float = MAX_LENGTH_M) -> None:
    """Refuse NaN/inf vertices (naming how many) and vertices beyond ``limit`` (1 km)."""
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 3:  # a reader's garbage from a broken file
        problem = f"vertices of shape {vertices.shape}, not (N, 3)"
        raise TaskFileError(file, field_name, problem, ErrorCode.INVALID_MESH)
    bad = int(np.count_nonzero(~np.all(np.isfinite(vertices), axis=1)))
    if bad:
        problem = f"{bad:,} of {len(vertices):,} vertices are NaN or inf"
        raise TaskFileError(file, field_name, problem, ErrorCode.INVALID_MESH)
    check_lengths(vertices, file, f"{field_name} vertex", limit)


def check_not_soup(faces: np.ndarray, vertices: np.ndarray, file: str, field_name: str) -> None:
    """Refuse a triangle soup: most triangles share no edge with any other, even with corners
    merged by position (an OBJ's split normals do not count). Decomposition and contact
    measurement of a soup grow without bound; a real CAD surface has next to no loose triangles."""
    faces = np.asarray(faces)
    if len(faces) < SOUP_MIN_TRIANGLES:
        return
    _, ids = np.unique(np.round(np.asarray(vertices, float), 9), axis=0, return_inverse=True)
    corners = ids.reshape(-1)[faces]
    edges = np.sort(corners[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, edge_ids, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    shared = (counts[edge_ids.reshape(-1)] > 1).reshape(-1, 3).any(axis=1)
    loose = int(np.count_nonzero(~shared))
    if loose > SOUP_FRACTION * len(faces):
        problem = f"{loose:,} of {len(faces):,} triangles share no edge with another (a triangle soup)"
        raise TaskFileError(file, field_name, problem, ErrorCode.INVALID_MESH)


# ----------------------------------------------------------------------------- mesh files


def mesh_bytes_limit(max_triangles: int) -> int:
    """The largest mesh file (bytes) a mesh of ``max_triangles`` triangles may need."""
    return 4096 + BYTES_PER_TRIANGLE * max_triangles


def check_mesh_file(path: Path, name: str, field_name: str, max_triangles: int) -> None:
    """Refuse a mesh file by its size and its counted triangles, before it is parsed."""
    size = path.stat().st_size
    if size > mesh_bytes_limit(max_triangles):
        problem = (
            f"{size:,} bytes, more than a mesh of limits.max_triangles_per_mesh"
            f" ({max_triangles:,}) needs ({mesh_bytes_limit(max_triangles):,})"
        )
        raise TaskFileError(name, field_name, problem, ErrorCode.INVALID_MESH)
    counter = _COUNTERS.get(path.suffix.lower())
    count, exact = counter(path, max_triangles) if counter else (0, True)
    if count > max_triangles:
        counted = f"{count:,}" if exact else f"at least {count:,}"
        problem = f"{counted} triangles, more than limits.max_triangles_per_mesh ({max_triangles:,})"
        raise TaskFileError(name, field_name, problem, ErrorCode.INVALID_MESH)


def _count_stl(path: Path, limit: int) -> tuple[int, bool]:
    """A binary STL states its count in bytes 80-84 (and is 84 + 50 n bytes long); an ASCII
    one is counted by its ``endfacet`` lines, streaming, up to just past ``limit``."""
    with open(path, "rb") as handle:
        header = handle.read(84)
    if len(header) == 84:
        count = int(np.frombuffer(header[80:], dtype="<u4")[0])
        if path.stat().st_size == 84 + 50 * count:
            return count, True
    return _count_token(path, b"endfacet", limit)


def _count_obj(path: Path, limit: int) -> tuple[int, bool]:
    """Face lines of an OBJ (each at least one triangle), streaming, up to just past ``limit``."""
    return _count_token(path, b"\nf ", limit)


def _count_ply(path: Path, limit: int) -> tuple[int, bool]:
    """The face count a PLY header states (``element face N``); a header that states none is 0."""
    with open(path, "rb") as handle:
        header = handle.read(4096)
    header = header.split(b"end_header", 1)[0]
    match = re.search(rb"element\s+face\s+(\d+)", header)
    return (int(match.group(1)) if match else 0), True


def _count_token(path: Path, token: bytes, limit: int) -> tuple[int, bool]:
    """Occurrences of ``token`` in a file read in 1 MB chunks, stopping once past ``limit``
    (then the count is a lower bound: ``(count, exact)``)."""
    count, tail = 0, b""
    with open(path, "rb") as handle:
        while count <= limit and (chunk := handle.read(_CHUNK)):
            block = tail + chunk
            count += block.count(token)
            tail = block[1 - len(token) :]  # shorter than the token: never counted twice
        exact = not handle.read(1)
    return count, exact


_COUNTERS = {".stl": _count_stl, ".obj": _count_obj, ".ply": _count_ply}
