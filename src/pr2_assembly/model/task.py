"""Task folders (the paper's Figure 4.2 inputs): parts, poses, grasps, obstacles, parking lot.

A folder holds ``task.yaml`` plus mesh files (STL/OBJ/PLY, read by trimesh), or MSL-style raw
files (see :mod:`pr2_assembly.model.msl_format`). Poses in files are ``[x, y, z, alpha, beta, gamma]``
(m, rad, ``R = Rz(gamma) Ry(beta) Rx(alpha)``); in memory they are 4x4 arrays in the world frame.
A grasp is the PR2 ``gripper_tool_frame`` pose in the part frame: tool x is the approach
direction, the fingers close along tool y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model.connections import Contacts
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.geometry import pose_error, pose_from_xyzrpy
from pr2_assembly.model.input_limits import (
    MAX_LENGTH_M,
    MAX_NUMBER,
    check_lengths,
    check_mesh_file,
    check_not_soup,
    check_pose_vector,
    check_text,
    check_vertices,
    short_repr,
)

GRIPPER_MAX_OPENING_M = 0.09  # r_gripper_joint upper limit, pr2_description gripper.urdf.xacro
MAX_TRIANGLES_PER_MESH = 200_000  # default; a task raises it with limits.max_triangles_per_mesh
DEFAULT_DENSITY = 600.0  # kg/m^3, pine/plywood furniture board
ARM_CHOICES = ("right", "left", "any")


@dataclass(frozen=True, eq=False)
class Grasp:
    """A gripper tool-frame pose ``tool_in_part`` (4x4) on a part; ``width`` is the jaw gap (m)."""

    name: str
    arm: str
    tool_in_part: np.ndarray
    width: float


MAX_PUSH_M = 0.2  # a push is a short straight slide home, not a carry


@dataclass(frozen=True, eq=False)
class Push:
    """A part let go short of its goal and pushed home by the closed gripper behind it.

    ``direction`` (3,): the unit insertion direction in the world (the reverse of the way the
    part comes out); ``distance_m``: how far short of the goal along it the part is let go.
    """

    direction: np.ndarray
    distance_m: float

    def release(self, goal: np.ndarray) -> np.ndarray:
        """The release pose (4x4) of a part whose goal is ``goal``."""
        pose = np.array(goal, dtype=float)
        pose[:3, 3] -= self.distance_m * self.direction
        return pose

    def as_data(self) -> dict:
        """The task.yaml entry."""
        direction = [round(float(v), 9) for v in self.direction]
        return {"direction": direction, "distance_m": round(self.distance_m, 9)}


@dataclass(frozen=True, eq=False)
class Part:
    """A movable part: mesh in its own frame, initial and goal poses (4x4, world), mass (kg)."""

    name: str
    mesh: trimesh.Trimesh
    mesh_file: str
    initial: np.ndarray
    goal: np.ndarray
    mass: float
    grasps: tuple[Grasp, ...] = ()
    grasp_pairs: tuple[tuple[str, str], ...] = ()  # (right-arm grasp, left-arm grasp)
    push: Push | None = None  # let go short of the goal and pushed home (see :class:`Push`)
    squeezes: tuple = ()  # two-handed squeezes (:class:`.squeeze_hold.SqueezeHold`), after the grasps

    @property
    def release(self) -> np.ndarray:
        """Where the part is let go (4x4, world): its goal, or short of it by its push."""
        return self.goal if self.push is None else self.push.release(self.goal)

    def grasp(self, name: str) -> Grasp:
        """The grasp called ``name``."""
        for grasp in self.grasps:
            if grasp.name == name:
                return grasp
        raise KeyError(f"part {self.name} has no grasp {name!r}")

    @property
    def needs_move(self) -> bool:
        """False when the part already lies at its goal (1 mm, 0.01 rad)."""
        dpos, drot = pose_error(self.initial, self.goal)
        return dpos > 1e-3 or drot > 1e-2


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A static obstacle (floor, work table, rack): mesh and world pose (4x4)."""

    name: str
    mesh: trimesh.Trimesh
    mesh_file: str
    pose: np.ndarray


@dataclass(frozen=True)
class ParkingLot:
    """Axis-aligned rectangle ``[lower, upper]`` (x, y) on a support surface at height ``z`` (m)."""

    lower: tuple[float, float]
    upper: tuple[float, float]
    z: float


@dataclass(frozen=True)
class Surface:
    """A named support top (a table's): rectangle ``[lower, upper]`` (x, y) at height ``z`` (m)."""

    name: str
    lower: tuple[float, float]
    upper: tuple[float, float]
    z: float

    def holds(self, position, tolerance_m: float = 0.05) -> bool:
        """True when ``position`` (3,) lies over the rectangle, at most ``tolerance_m`` off its edges."""
        x, y = float(position[0]), float(position[1])
        (x0, y0), (x1, y1) = self.lower, self.upper
        return x0 - tolerance_m <= x <= x1 + tolerance_m and y0 - tolerance_m <= y <= y1 + tolerance_m


@dataclass(frozen=True, eq=False)
class RobotSetup:
    """PR2 base_footprint pose in the world (4x4) and torso_lift_joint position (m)."""

    base_pose: np.ndarray
    torso_height: float


@dataclass(frozen=True, eq=False)
class Task:
    """A whole assembly problem loaded from a task folder.

    ``robot`` is None for a free-flying task (``robot: none``, MSL folders): object paths only,
    no PR2 reach, carry or support checks, and gravity (support) only when ``gravity`` is True.
    ``step_m`` is the task's own collision-check step (MSL's ``PlannerDeltaT``, task units),
    None to derive it from the task's size. ``files`` names the file each field came from
    (``"parts[p].initial"`` -> ``"InitialState0"``) where it is not ``task.yaml``.
    """

    name: str
    root: Path
    parts: tuple[Part, ...]
    obstacles: tuple[Obstacle, ...]
    parking_lot: ParkingLot | None
    robot: RobotSetup | None
    workspace: tuple[np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.array([-0.5, -1.2, 0.0]), np.array([1.5, 1.2, 2.0]))
    )
    gravity: bool = True
    step_m: float | None = None
    files: dict = field(default_factory=dict)
    contacts: Contacts = field(default_factory=Contacts)  # contact tolerance, overlaps, fasteners

    @property
    def contact_tolerance_m(self) -> float:
        """Overlap (m) of two bodies at rest or in a straight insertion that is not a collision."""
        return self.contacts.tolerance_m

    @property
    def free_flying(self) -> bool:
        """True when no robot carries the parts (object paths only)."""
        return self.robot is None

    def file_for(self, field_name: str) -> str:
        """The file a field was read from (``task.yaml`` unless ``files`` says otherwise)."""
        return str(self.files.get(field_name, self.root / "task.yaml"))

    surfaces: tuple[Surface, ...] = ()
    unit: str = "m"  # length unit of the task's numbers; "" for an MSL folder (MSL has no unit)
    collision_pairs: frozenset | None = None  # part-name pairs that collide; None: every pair

    def length_text(self, value: float) -> str:
        """A length (task units) for a message: mm for a task in metres, else the bare number."""
        if self.unit == "m":
            return f"{value * 1000:.2f} mm"
        return f"{value:.4g}" + (f" {self.unit}" if self.unit else "")

    def collides(self, a: str, b: str) -> bool:
        """True when parts ``a`` and ``b`` must not overlap (MSL's ``CollisionPairs``)."""
        return (
            self.collision_pairs is None or (a, b) in self.collision_pairs or (b, a) in self.collision_pairs
        )

    def surface_at(self, position) -> str:
        """Name of the first surface under ``position`` (3,), ``""`` when none is."""
        return next((s.name for s in self.surfaces if s.holds(position)), "")

    def part(self, name: str) -> Part:
        """The part called ``name``."""
        for part in self.parts:
            if part.name == name:
                return part
        raise KeyError(f"task {self.name} has no part {name!r}")


# ----------------------------------------------------------------------------- field readers


def read_vector(value, length: int, file: str, field_name: str) -> np.ndarray:
    """A finite float vector of exactly ``length`` entries, each within 1 km, else a one-line
    TaskFileError."""
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise TaskFileError(file, field_name, f"expected a list of {length} numbers, got {short_repr(value)}")
    if any(isinstance(v, bool) for v in value):  # float(True) == 1.0: a YAML typo, not a number
        raise TaskFileError(file, field_name, f"a boolean is not a number in {short_repr(value)}")
    try:
        vec = np.array([float(v) for v in value])
    except (TypeError, ValueError, OverflowError):
        raise TaskFileError(file, field_name, f"not a number in {short_repr(value)}") from None
    if not np.all(np.isfinite(vec)):
        raise TaskFileError(file, field_name, f"NaN or inf in {short_repr(value)}", ErrorCode.INVALID_POSE)
    check_lengths(vec, file, field_name)
    return vec


def read_pose(value, file: str, field_name: str) -> np.ndarray:
    """``[x, y, z, alpha, beta, gamma]`` -> 4x4 pose, validated (see :mod:`.input_limits`)."""
    vec = read_vector(value, 6, file, field_name)
    check_pose_vector(vec, file, field_name)
    return pose_from_xyzrpy(vec)


def read_number(value, file: str, field_name: str, positive: bool = True, limit: float = MAX_NUMBER) -> float:
    """A finite (positive) float no larger than ``limit`` in size."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TaskFileError(file, field_name, f"expected a number, got {short_repr(value)}")
    try:
        number = float(value)
    except OverflowError:  # a YAML integer of 400 digits
        number = math.inf
    if not math.isfinite(number) or (positive and number <= 0.0):
        raise TaskFileError(file, field_name, f"expected a finite positive number, got {short_repr(value)}")
    check_lengths(np.array([number]), file, field_name, limit)
    return number


def check_keys(mapping, allowed: set[str], required: set[str], file: str, where: str) -> None:
    """Reject unknown keys and missing required keys of a YAML mapping."""
    if not isinstance(mapping, dict):
        raise TaskFileError(file, where, f"expected a mapping, got {type(mapping).__name__}")
    unknown = sorted(short_repr(k, quote=False) for k in set(mapping) - allowed)  # keys of any type
    if unknown:
        raise TaskFileError(file, f"{where}.{unknown[0]}", "unknown key")
    missing = sorted(required - set(mapping))
    if missing:
        raise TaskFileError(file, f"{where}.{missing[0]}", "required key is missing")


def resolve_inside(root: Path, relative, file: str, field_name: str) -> Path:
    """``root / relative`` if it stays inside the task folder and exists."""
    if not isinstance(relative, str) or not relative:
        raise TaskFileError(file, field_name, f"expected a file name, got {short_repr(relative)}")
    check_text(relative, file, field_name)
    path = (root / relative).resolve()
    if not path.is_relative_to(root.resolve()):
        raise TaskFileError(file, field_name, f"path {relative!r} escapes the task folder")
    if not path.is_file():
        raise TaskFileError(file, field_name, f"file {relative!r} not found", ErrorCode.FILE_NOT_FOUND)
    return path


def load_mesh(
    path: Path, field_name: str, root: Path | None = None, max_triangles: int = MAX_TRIANGLES_PER_MESH
) -> trimesh.Trimesh:
    """Read a mesh file; reject unreadable, empty, degenerate, non-finite or too large meshes.

    Errors name ``path`` relative to the task folder ``root`` (as task.yaml names it). A mesh of
    more than ``max_triangles`` triangles is refused before parsing, from its size and its
    counted triangles (:func:`.input_limits.check_mesh_file`): planning time and memory grow
    with it. NaN or inf corners are counted as written (trimesh would drop their triangles).
    """
    name = _relative_name(path, root)
    check_mesh_file(path, name, field_name, max_triangles)
    raw = _read_mesh(path, name, field_name, process=False)  # as written: NaN corners not yet dropped
    if isinstance(raw, trimesh.Trimesh):
        check_vertices(raw.vertices, name, field_name)
    mesh = _read_mesh(path, name, field_name, process=True)
    mesh = check_mesh(_geometry_only(mesh), name, field_name)
    _check_triangles(len(mesh.faces), name, field_name, max_triangles)
    return mesh


def _read_mesh(path: Path, name: str, field_name: str, process: bool):
    try:
        return trimesh.load(path, force="mesh", process=process)
    except ImportError as exc:  # trimesh imports some readers late: the mesh itself may be fine
        problem = f"cannot read meshes: missing Python dependency {exc.name or exc} (see requirements.txt)"
        raise TaskFileError(name, field_name, problem, ErrorCode.INTERNAL) from None
    except Exception as exc:  # trimesh raises many types for a broken file
        problem = f"unreadable mesh ({exc})"
        raise TaskFileError(name, field_name, problem, ErrorCode.INVALID_MESH) from None


def _relative_name(path: Path, root: Path | None) -> str:
    if root is not None and path.resolve().is_relative_to(root.resolve()):
        return str(path.resolve().relative_to(root.resolve()))
    return path.name


def _check_triangles(count: int, name: str, field_name: str, limit: int) -> None:
    if count > limit:
        problem = f"{count:,} triangles, more than limits.max_triangles_per_mesh ({limit:,})"
        raise TaskFileError(name, field_name, problem, ErrorCode.INVALID_MESH)


def _geometry_only(mesh):
    """The triangles with vertices merged by position: an OBJ's texture seams and per-face
    normals split its vertices, which makes a closed mesh look open (every triangle its own
    component). Colours and UVs are not used here."""
    if not isinstance(mesh, trimesh.Trimesh) or len(np.unique(mesh.vertices, axis=0)) == len(mesh.vertices):
        return mesh
    return trimesh.Trimesh(mesh.vertices, mesh.faces)


def check_mesh(mesh, file: str, field_name: str, limit: float = MAX_LENGTH_M) -> trimesh.Trimesh:
    """Reject empty, non-finite, far-out (beyond ``limit``), soup-like or zero-volume meshes."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise TaskFileError(file, field_name, "empty mesh (no triangles)", ErrorCode.INVALID_MESH)
    check_vertices(mesh.vertices, file, field_name, limit)
    check_not_soup(mesh.faces, mesh.vertices, file, field_name)
    if np.min(mesh.extents) < 1e-4 or mesh.area < 1e-8:
        raise TaskFileError(file, field_name, "degenerate mesh (flat or zero-size)", ErrorCode.INVALID_MESH)
    return mesh
