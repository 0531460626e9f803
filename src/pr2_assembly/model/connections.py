"""Contact settings and fasteners of a task: ``contact_tolerance_m``, ``overlaps``, ``connections``,
``fasten`` (the ``task.yaml`` keys), parsed into plain frozen records.

A *connection* stands for what the PR2 does not do itself (turning a screw, tapping a dowel,
locking a cam, waiting for glue): once a part is seated, it is rigidly fixed to the connected
part. ``fasten: contact`` connects every part to the parts it touches at its goal.

A ``screw`` may carry its thread (:class:`ThreadAxis`, as ``make_task`` measures it): ``axis``
(unit direction), ``point`` (on the axis), both in the mesh frame of the first of ``parts``,
``pitch_m`` (axial advance per turn, positive for a right-handed thread about ``axis``),
``radius_m`` (outer radius) and ``length_m`` (axial extent of the thread, centred on ``point``).
The planners then move the pair apart only along the axis, and every judge of contact (the task
planner's removal sweeps, make_task's order check through them, the simulator) leaves out the
contacts between the two inside the thread's cylinder while they are coaxial (:func:`coaxial`,
:func:`in_thread`: one rule): a thread moved along its axis turns as it goes (a screw motion),
which a straight motion stands for once the flanks are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pr2_assembly.model.errors import TaskFileError

CONNECTION_TYPES = ("screw", "dowel", "cam", "glue")
FASTEN_CHOICES = ("none", "contact")
DEFAULT_CONTACT_TOLERANCE_M = 1e-3
MAX_CONTACT_TOLERANCE_M = 0.01  # larger "tolerances" would hide modelling errors


THREAD_KEYS = ("axis", "point", "pitch_m", "radius_m", "length_m")
THREAD_MARGIN_M = 2e-3  # around the thread's cylinder: its crests' contacts are left out too
COAXIAL_M = 3e-3  # a threaded pair's axes this close (and this parallel) are in the thread
COAXIAL_RAD = 0.05


@dataclass(frozen=True)
class ThreadAxis:
    """A screw's thread in the frame of the connection's first part (m; ``axis`` unit)."""

    axis: tuple[float, float, float]
    point: tuple[float, float, float]
    pitch_m: float
    radius_m: float
    length_m: float

    def in_world(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point (3,), unit axis (3,)) in the world, the first part at ``pose`` (4, 4)."""
        return pose[:3, :3] @ np.asarray(self.point) + pose[:3, 3], pose[:3, :3] @ np.asarray(self.axis)


def coaxial(point: np.ndarray, axis: np.ndarray, other_point: np.ndarray, other_axis: np.ndarray) -> bool:
    """Are the thread's axis as the first part carries it (``point``, unit ``axis``, (3,) world)
    and as the second carries it (``other_point``, ``other_axis``) within :data:`COAXIAL_M` and
    :data:`COAXIAL_RAD` of each other?"""
    offset = np.asarray(other_point) - np.asarray(point)
    if np.linalg.norm(offset - (offset @ axis) * axis) > COAXIAL_M:
        return False
    return float(np.asarray(axis) @ np.asarray(other_axis)) >= np.cos(COAXIAL_RAD)


def in_thread(points, point: np.ndarray, axis: np.ndarray, thread: ThreadAxis) -> np.ndarray:
    """(n,) bool: which ``points`` (n, 3) lie in ``thread``'s cylinder (its radius and length,
    centred on ``point`` along unit ``axis``, world), grown by :data:`THREAD_MARGIN_M`."""
    rel = np.asarray(points, float).reshape(-1, 3) - point
    along = rel @ axis
    radial = np.linalg.norm(rel - np.outer(along, axis), axis=1)
    inside = radial <= thread.radius_m + THREAD_MARGIN_M
    return inside & (np.abs(along) <= thread.length_m / 2 + THREAD_MARGIN_M)


@dataclass(frozen=True, eq=False)
class ThreadPair:
    """A screw's two parts and its thread: ``first`` carries ``thread`` (in its frame);
    ``first_in_second`` (4, 4) is the first part's goal in the second's frame (where the second
    carries its copy of the axis)."""

    first: str
    second: str
    thread: ThreadAxis
    first_in_second: np.ndarray

    def cylinder(self, first_pose: np.ndarray, second_pose: np.ndarray):
        """(point (3,), unit axis (3,)) of the thread in the world, carried by the first part at
        ``first_pose`` (4, 4), while the second at ``second_pose`` is coaxial with it; else None."""
        point, axis = self.thread.in_world(first_pose)
        other_point, other_axis = self.thread.in_world(second_pose @ self.first_in_second)
        return (point, axis) if coaxial(point, axis, other_point, other_axis) else None

    def leave_out(self, first_pose: np.ndarray, second_pose: np.ndarray):
        """``drop(points (n, 3)) -> (n,) bool``: the contact points the screw rule leaves out at
        these poses (those in the thread's cylinder while coaxial; none otherwise)."""
        found = self.cylinder(first_pose, second_pose)
        if found is None:
            return lambda points: np.zeros(len(np.asarray(points).reshape(-1, 3)), bool)
        return lambda points: in_thread(points, *found, self.thread)


@dataclass(frozen=True)
class Connection:
    """A fastener between two parts (names), of one of :data:`CONNECTION_TYPES`; a screw may
    carry its :class:`ThreadAxis`."""

    parts: tuple[str, str]
    type: str
    thread: ThreadAxis | None = None

    def as_data(self) -> dict:
        """The ``connections`` entry of task.yaml."""
        data = {"parts": list(self.parts), "type": self.type}
        if self.thread is not None:
            data.update({key: _plain(getattr(self.thread, key)) for key in THREAD_KEYS})
        return data


def _plain(value):
    return [float(v) for v in value] if isinstance(value, tuple) else float(value)


@dataclass(frozen=True)
class Contacts:
    """How a task treats contact: tolerance (m), allowed overlaps, fasteners, the default rule."""

    tolerance_m: float = DEFAULT_CONTACT_TOLERANCE_M
    overlaps: tuple[tuple[str, str, float], ...] = ()
    connections: tuple[Connection, ...] = ()
    fasten: str = "none"

    def allowance(self, a: str, b: str) -> float:
        """Deepest penetration (m) of the exact surfaces accepted between bodies ``a`` and ``b``,
        at rest or along a motion: the tolerance, and for a pair listed under ``overlaps`` its
        listed depth plus the tolerance. A listed depth is itself a measurement (the loader's,
        rounded up), and contact within the tolerance on top of it is what every other pair
        gets. The one rule of the loader's goal and initial checks, the task planner's exact
        surface sweeps, the object planner's contact probe and the simulator's held surfaces."""
        listed = self.listed_depth(a, b)
        return self.tolerance_m if listed is None else listed + self.tolerance_m

    def listed_depth(self, a: str, b: str) -> float | None:
        """The depth (m) listed under ``overlaps`` for ``a`` and ``b`` (the deepest entry), or None."""
        pair = {a, b}
        listed = [depth for x, y, depth in self.overlaps if {x, y} == pair]
        return max(listed) if listed else None

    def allowed_depth(self, a: str, b: str) -> float:
        """How much deeper (m) than where it starts a contact between ``a`` and ``b`` may grow:
        the tolerance, or a listed overlap's depth where that is larger. Judged on solid pieces
        (a removal sweep's piece against its depth at the goal, a pushed part's ODE contacts
        against theirs when the push began, a held part's ODE contacts); the exact surfaces are
        judged by :meth:`allowance`."""
        listed = self.listed_depth(a, b)
        return max(self.tolerance_m, listed or 0.0)

    def threads(self) -> list[Connection]:
        """The screw connections that carry a thread axis."""
        return [c for c in self.connections if c.thread is not None]

    def overlap_pairs(self) -> set[frozenset]:
        """The pairs listed under ``overlaps`` (frozensets of two names)."""
        return {frozenset((a, b)) for a, b, _ in self.overlaps}


def read_contacts(data: dict, part_names: set[str], file: str) -> Contacts:
    """The four keys of ``data`` (the task.yaml mapping); missing keys take their defaults."""
    tolerance = data.get("contact_tolerance_m", DEFAULT_CONTACT_TOLERANCE_M)
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)):
        raise TaskFileError(file, "contact_tolerance_m", f"expected a number of metres, got {tolerance!r}")
    if not 0.0 <= float(tolerance) <= MAX_CONTACT_TOLERANCE_M:
        problem = f"{tolerance} outside [0, {MAX_CONTACT_TOLERANCE_M}] m"
        raise TaskFileError(file, "contact_tolerance_m", problem)
    fasten = data.get("fasten", "none")
    if fasten not in FASTEN_CHOICES:
        raise TaskFileError(file, "fasten", f"expected one of {FASTEN_CHOICES}, got {fasten!r}")
    return Contacts(
        tolerance_m=float(tolerance),
        overlaps=tuple(_overlap(o, i, part_names, file) for i, o in enumerate(_list(data, "overlaps", file))),
        connections=tuple(
            _connection(c, i, part_names, file) for i, c in enumerate(_list(data, "connections", file))
        ),
        fasten=fasten,
    )


def _list(data: dict, key: str, file: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise TaskFileError(file, key, "expected a list")
    return value


def _pair(value, part_names: set[str], file: str, where: str) -> tuple[str, str]:
    if not isinstance(value, list) or len(value) != 2 or value[0] == value[1]:
        raise TaskFileError(file, where, f"expected two different part names, got {value!r}")
    for name in value:
        if not isinstance(name, str) or name not in part_names:
            raise TaskFileError(file, where, f"{name!r} is not a part of this task")
    return value[0], value[1]


def _overlap(item, index: int, part_names: set[str], file: str) -> tuple[str, str, float]:
    where = f"overlaps[{index}]"
    if not isinstance(item, list) or len(item) != 3:
        raise TaskFileError(file, where, f"expected [part_a, part_b, max_depth_m], got {item!r}")
    a, b = _pair(item[:2], part_names, file, where)
    depth = item[2]
    if isinstance(depth, bool) or not isinstance(depth, (int, float)) or not 0.0 < depth <= 0.05:
        raise TaskFileError(file, f"{where}[2]", f"expected a depth in (0, 0.05] m, got {depth!r}")
    return a, b, float(depth)


def _connection(item, index: int, part_names: set[str], file: str) -> Connection:
    where = f"connections[{index}]"
    if not isinstance(item, dict) or not {"parts", "type"} <= set(item) <= {"parts", "type", *THREAD_KEYS}:
        raise TaskFileError(file, where, f"expected {{parts: [a, b], type: ...}}, got {item!r}")
    if item["type"] not in CONNECTION_TYPES:
        problem = f"expected one of {CONNECTION_TYPES}, got {item['type']!r}"
        raise TaskFileError(file, f"{where}.type", problem)
    parts = _pair(item["parts"], part_names, file, f"{where}.parts")
    thread = _thread(item, file, where) if set(item) & set(THREAD_KEYS) else None
    return Connection(parts, item["type"], thread)


def _thread(item: dict, file: str, where: str) -> ThreadAxis:
    """The thread keys of a screw entry: all of them, axis a unit vector, sizes positive."""
    if item["type"] != "screw" or not set(THREAD_KEYS) <= set(item):
        problem = f"a thread needs type screw and all of {', '.join(THREAD_KEYS)}"
        raise TaskFileError(file, where, problem)
    axis, point = (_vector(item[k], file, f"{where}.{k}") for k in ("axis", "point"))
    if not abs(np.linalg.norm(axis) - 1.0) < 1e-3:
        raise TaskFileError(file, f"{where}.axis", f"expected a unit vector, got {list(axis)}")
    sizes = {}
    for key in ("pitch_m", "radius_m", "length_m"):
        value = item[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < abs(value) <= 1.0:
            raise TaskFileError(file, f"{where}.{key}", f"expected a length in (0, 1] m, got {value!r}")
        sizes[key] = float(value)
    if sizes["radius_m"] < 0 or sizes["length_m"] < 0:
        raise TaskFileError(file, where, "expected a positive radius_m and length_m")
    return ThreadAxis(axis, point, **sizes)


def _vector(value, file: str, where: str) -> tuple[float, float, float]:
    ok = isinstance(value, list) and len(value) == 3
    if not ok or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise TaskFileError(file, where, f"expected [x, y, z], got {value!r}")
    return tuple(float(v) for v in value)
