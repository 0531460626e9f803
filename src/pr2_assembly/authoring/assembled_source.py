"""Read an assembled model: a folder of meshes in the assembled frame, or a YAML of parts.

Two shapes, as CAD exports come:

- a folder with one mesh file (STL/OBJ/PLY) a part, every vertex in the assembled frame; the part
  is named after the file, its frame is put at the centre of its bounding box (axes of the
  assembled frame);
- a YAML file ``parts: [{name, mesh, pose}]`` (or a bare list), ``mesh`` relative to the YAML's
  folder, ``pose`` ``[x, y, z, alpha, beta, gamma]`` (m, rad; URDF rpy) of the part frame in the
  assembled frame; an optional ``density`` (kg/m^3, the part's material as CAD has it: glass,
  steel) replaces the task loader's default for that part.

Meshes are loaded as they are (open, degenerate or hollow): what the task loader accepts is the
loader's business, and the meshes are written out unchanged but for the re-centring.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model import safe_yaml
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.input_limits import check_text, short_repr
from pr2_assembly.model.task import check_keys, load_mesh, read_number, read_pose, resolve_inside

MESH_SUFFIXES = (".stl", ".obj", ".ply")


@dataclass(frozen=True, eq=False)
class SourcePart:
    """One part of an assembled model.

    Attributes
    ----------
    name : str
    mesh : trimesh.Trimesh
        Geometry in the part frame (m).
    assembled : (4, 4) ndarray
        Part frame in the assembled frame.
    density : float or None
        kg/m^3 when the source gives it, else None (the task loader's default).
    stays : bool
        The source says this part stays put while the others are assembled onto it
        (FurnitureBench's part 0): make_task's base when no ``--base`` is given.
    """

    name: str
    mesh: trimesh.Trimesh
    assembled: np.ndarray
    density: float | None = None
    stays: bool = False

    def world_mesh(self, frame: np.ndarray) -> trimesh.Trimesh:
        """The mesh posed at ``frame @ assembled`` (a copy)."""
        return self.mesh.copy().apply_transform(frame @ self.assembled)


def read_source(path) -> list[SourcePart]:
    """The parts of an assembled model (folder of meshes or YAML), in file order.

    Raises
    ------
    TaskFileError
        One line naming the file and field for a missing source, an unreadable mesh, a bad pose,
        duplicate names, or fewer than two parts.
    """
    path = Path(path)
    if path.is_dir():
        parts = _from_folder(path)
    elif path.is_file():
        parts = _from_yaml(path)
    else:
        raise TaskFileError(str(path), None, "assembled model not found (a folder of meshes or a YAML)")
    names = [p.name for p in parts]
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate:
        raise TaskFileError(str(path), "parts", f"duplicate part name {duplicate!r}")
    if len(parts) < 2:
        raise TaskFileError(str(path), "parts", f"an assembly needs two or more parts, got {len(parts)}")
    return parts


def _centred(name: str, mesh: trimesh.Trimesh) -> SourcePart:
    centre = mesh.bounds.mean(axis=0)
    assembled = np.eye(4)
    assembled[:3, 3] = centre
    return SourcePart(name, mesh.copy().apply_translation(-centre), assembled)


def _from_folder(folder: Path) -> list[SourcePart]:
    files = sorted(f for f in folder.iterdir() if f.suffix.lower() in MESH_SUFFIXES)
    return [_centred(f.stem, load_mesh(f, f"{f.name}")) for f in files]


def _from_yaml(file: Path) -> list[SourcePart]:
    data = safe_yaml.load_file(file)  # size, nesting and alias expansion capped
    items = data.get("parts") if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise TaskFileError(str(file), "parts", "expected a list of {name, mesh, pose}")
    return [_yaml_part(file, item, i) for i, item in enumerate(items)]


def _yaml_part(file: Path, item, index: int) -> SourcePart:
    where = f"parts[{index}]"
    check_keys(item, {"name", "mesh", "pose", "density"}, {"name", "mesh", "pose"}, str(file), where)
    name = item["name"]
    if not isinstance(name, str) or not name or "/" in name or " " in name:
        raise TaskFileError(str(file), f"{where}.name", f"expected a plain name, got {short_repr(name)}")
    check_text(name, str(file), f"{where}.name")
    mesh_path = resolve_inside(file.parent, item["mesh"], str(file), f"parts[{name}].mesh")
    mesh = load_mesh(mesh_path, f"parts[{name}].mesh")
    pose = read_pose(item["pose"], str(file), f"parts[{name}].pose")
    density = item.get("density")
    if density is not None:
        density = read_number(density, str(file), f"parts[{name}].density")
    return SourcePart(name, mesh, pose, density)
