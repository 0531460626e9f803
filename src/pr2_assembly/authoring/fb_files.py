"""FurnitureBench's files read as data: the part list, the assembled poses and get_mat's convention.

The model files (``furniture/<model>.py``) are Python classes that need Isaac Gym to import; they
are parsed with :mod:`ast` instead, and only these statement shapes are read:

- ``furniture_conf = config["furniture"]["<model>"]`` (the config key of the model);
- ``self.parts = [Cls(furniture_conf["<key>"], <index>), ...]`` (part index -> config key);
- ``self.assembled_rel_poses[(a, b)] = [<pose>, ...]`` or ``= self.assembled_rel_poses[(c, d)]``
  (an alias: alike parts share one list of alternative slots);

where ``<pose>`` is ``get_mat([x, y, z], [rx, ry, rz])`` of numeric literals (``np.pi``,
arithmetic), or a product of them with ``@``. ``get_mat``'s rotation order is read from
``utils/pose.py`` (``R = Rz @ Ry @ Rx`` in ``rot_mat``). ``config.py``'s ``asset_file`` gives each
part's URDF, whose ``<mesh filename>`` is the mesh, and ``reset_ori`` how it lies at the start
(the base part's gives the model's up). Anything else is a one-line
:class:`~pr2_assembly.model.errors.TaskFileError` naming the file and line.
"""

from __future__ import annotations

import ast
import math
import operator
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from pr2_assembly.model.errors import TaskFileError

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def _axis_rotation(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    rot = np.eye(3)
    rot[i, i], rot[i, j], rot[j, i], rot[j, j] = c, -s, s, c
    return rot


def rotation_order(pose_py: Path) -> str:
    """Axes of ``rot_mat``'s product, left to right (``"zyx"`` for ``R = Rz @ Ry @ Rx``)."""
    tree = ast.parse(pose_py.read_text(), str(pose_py))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == "rot_mat":
            for stmt in ast.walk(node):
                if isinstance(stmt, ast.Assign) and isinstance(stmt.value, ast.BinOp):
                    names = _matmul_names(stmt.value)
                    if names and all(n[:1] == "R" and n[1:] in ("x", "y", "z") for n in names):
                        return "".join(n[1] for n in names)
    raise TaskFileError(str(pose_py), "rot_mat", "no 'R = Ra @ Rb @ Rc' product found")


def _matmul_names(node) -> list[str] | None:
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
        left, right = _matmul_names(node.left), _matmul_names(node.right)
        return left + right if left and right else None
    return None


class PoseReader:
    """Evaluates the pose expressions of one model file (``get_mat`` with literal lists)."""

    def __init__(self, file: Path, order: str):
        self.file, self.order = file, order

    def fail(self, node, problem: str):
        raise TaskFileError(str(self.file), f"line {getattr(node, 'lineno', '?')}", problem)

    def number(self, node) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = self.number(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.Attribute) and node.attr == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](self.number(node.left), self.number(node.right))
        return self.fail(node, f"expected a numeric literal, got {ast.unparse(node)!r}")

    def triple(self, node) -> list[float]:
        if not isinstance(node, (ast.List, ast.Tuple)) or len(node.elts) != 3:
            self.fail(node, f"expected three numbers, got {ast.unparse(node)!r}")
        return [self.number(e) for e in node.elts]

    def pose(self, node) -> np.ndarray:
        """4x4 of ``get_mat(pos, angles)`` or a ``@`` product of them (float64)."""
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            return self.pose(node.left) @ self.pose(node.right)
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "get_mat" and len(node.args) == 2:
            position, angles = self.triple(node.args[0]), self.triple(node.args[1])
            pose = np.eye(4)
            for axis in self.order:  # R = R_a @ R_b @ R_c, each about its axis by angles[axis]
                pose[:3, :3] = pose[:3, :3] @ _axis_rotation(axis, angles["xyz".index(axis)])
            pose[:3, 3] = position
            return pose
        return self.fail(node, f"expected get_mat([x, y, z], [rx, ry, rz]), got {ast.unparse(node)[:60]!r}")


def _subscript_key(node):
    """The literal key of ``x[key]`` (a string or a tuple of ints), else None."""
    if not isinstance(node, ast.Subscript):
        return None
    try:
        return ast.literal_eval(node.slice)
    except ValueError:
        return None


def _is_rel_poses(node) -> bool:
    return isinstance(node, ast.Subscript) and getattr(node.value, "attr", None) == "assembled_rel_poses"


def read_model_file(file: Path, order: str) -> tuple[str, dict, dict]:
    """``(config key, {part index: part key}, {(a, b): [4x4 alternatives]})`` of a model file."""
    reader, conf, parts, poses = PoseReader(file, order), None, {}, {}
    for node in ast.walk(ast.parse(file.read_text(), str(file))):
        if not isinstance(node, ast.Assign) or len(node.targets) != 1:
            continue
        target, value = node.targets[0], node.value
        if getattr(target, "id", None) == "furniture_conf" and isinstance(value, ast.Subscript):
            conf = _subscript_key(value)
        elif getattr(target, "attr", None) == "parts" and isinstance(value, ast.List):
            parts = {int(reader.number(c.args[1])): _subscript_key(c.args[0]) for c in value.elts}
        elif _is_rel_poses(target):
            key = _subscript_key(target)
            if _is_rel_poses(value):
                poses[key] = poses[_subscript_key(value)]  # alike parts: the same slots
            elif isinstance(value, ast.List):
                poses[key] = [reader.pose(e) for e in value.elts]
            else:
                reader.fail(value, "expected a list of get_mat(...) or another part's poses")
    if conf is None or not parts or not poses:
        raise TaskFileError(str(file), "assembled_rel_poses", "no parts or assembled poses found")
    return conf, parts, poses


def asset_files(config_py: Path, model: str) -> dict[str, str]:
    """``{part key: URDF path (relative to the package's assets)}`` from ``config.py``."""
    found = _part_fields(config_py, model, "asset_file")
    return {key: node.value for key, node in found.items() if isinstance(node, ast.Constant)}


def reset_rotation(config_py: Path, model: str, key: str, order: str) -> np.ndarray:
    """(3, 3) rotation of part ``key``'s first ``reset_ori`` in ``config.py``.

    ``reset_ori`` is a list (or a list times a count) of ``rot_mat(np.array([rx, ry, rz]), ...)``:
    how the part lies on FurnitureBench's table before its task starts, in a table frame whose
    z points down into the table (every part's highest point there is at z = 0).
    """
    field = f"furniture.{model}.{key}.reset_ori"
    node = _part_fields(config_py, model, "reset_ori").get(key)
    if node is None:
        raise TaskFileError(str(config_py), field, "missing")
    calls = [c for c in ast.walk(node) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "rot_mat"]
    if (
        not calls
        or not calls[0].args
        or not isinstance(calls[0].args[0], ast.Call)
        or not calls[0].args[0].args
    ):
        raise TaskFileError(str(config_py), field, "expected [rot_mat(np.array([rx, ry, rz]), ...), ...]")
    angles = PoseReader(config_py, order).triple(calls[0].args[0].args[0])
    rotation = np.eye(3)
    for axis in order:  # as get_mat: R = R_a @ R_b @ R_c
        rotation = rotation @ _axis_rotation(axis, angles["xyz".index(axis)])
    return rotation


def _part_fields(config_py: Path, model: str, field: str) -> dict:
    """``{part key: ast node of its field}`` under ``config["furniture"][model]``."""
    found: dict = {}

    def walk(node, path):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                name = key.value if isinstance(key, ast.Constant) else None
                if name == field and path[-3:-1] == ["furniture", model]:
                    found[path[-1]] = value
                walk(value, [*path, name])
        else:
            for child in ast.iter_child_nodes(node):
                walk(child, path)

    walk(ast.parse(config_py.read_text(), str(config_py)), [])
    return found


def urdf_mesh(urdf: Path, assets: Path) -> Path:
    """The mesh file of a one-link URDF (its collision geometry, scale 1 checked).

    The relative ``filename`` is resolved from the URDF's folder, else from each folder above it
    up to ``assets`` (some of the wheel's URDFs name their mesh from the folder above theirs).
    """
    try:
        mesh = ET.parse(urdf).getroot().find("link/collision/geometry/mesh")
    except (OSError, ET.ParseError) as exc:
        raise TaskFileError(str(urdf), None, f"not a readable URDF ({exc})") from None
    if mesh is None or mesh.get("filename") is None:
        raise TaskFileError(str(urdf), "collision/geometry/mesh", "no collision mesh")
    if [float(v) for v in mesh.get("scale", "1 1 1").split()] != [1.0, 1.0, 1.0]:
        raise TaskFileError(str(urdf), "mesh.scale", f"expected 1 1 1, got {mesh.get('scale')}")
    folder = urdf.parent
    while True:
        candidate = (folder / mesh.get("filename")).resolve()
        if candidate.is_file() or folder == assets or folder == folder.parent:
            return candidate
        folder = folder.parent
