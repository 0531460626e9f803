"""Contact settings and fasteners of a task: ``contact_tolerance_m``, ``overlaps``, ``connections``,
``fasten`` (the ``task.yaml`` keys), parsed into plain frozen records.

A *connection* stands for what the PR2 does not do itself (turning a screw, tapping a dowel,
locking a cam, waiting for glue): once a part is seated, it is rigidly fixed to the connected
part. ``fasten: contact`` connects every part to the parts it touches at its goal.
"""

from __future__ import annotations

from dataclasses import dataclass

from pr2_assembly.model.errors import TaskFileError

CONNECTION_TYPES = ("screw", "dowel", "cam", "glue")
FASTEN_CHOICES = ("none", "contact")
DEFAULT_CONTACT_TOLERANCE_M = 1e-3
MAX_CONTACT_TOLERANCE_M = 0.01  # larger "tolerances" would hide modelling errors


@dataclass(frozen=True)
class Connection:
    """A fastener between two parts (names), of one of :data:`CONNECTION_TYPES`."""

    parts: tuple[str, str]
    type: str


@dataclass(frozen=True)
class Contacts:
    """How a task treats contact: tolerance (m), allowed overlaps, fasteners, the default rule."""

    tolerance_m: float = DEFAULT_CONTACT_TOLERANCE_M
    overlaps: tuple[tuple[str, str, float], ...] = ()
    connections: tuple[Connection, ...] = ()
    fasten: str = "none"

    def allowed_depth(self, a: str, b: str) -> float:
        """Deepest penetration (m) accepted between bodies ``a`` and ``b`` at rest."""
        pair = {a, b}
        listed = [depth for x, y, depth in self.overlaps if {x, y} == pair]
        return max([self.tolerance_m, *listed])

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
    if not isinstance(item, dict) or set(item) != {"parts", "type"}:
        raise TaskFileError(file, where, f"expected {{parts: [a, b], type: ...}}, got {item!r}")
    if item["type"] not in CONNECTION_TYPES:
        problem = f"expected one of {CONNECTION_TYPES}, got {item['type']!r}"
        raise TaskFileError(file, f"{where}.type", problem)
    return Connection(_pair(item["parts"], part_names, file, f"{where}.parts"), item["type"])
