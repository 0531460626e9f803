"""FurnitureBench (PyPI ``furniture-bench==0.1``, MIT) models as assembled sources for make_task.

``tools/fetch_furniture_bench.sh`` (run by ``make setup``) puts the wheel's meshes, URDFs and
pose files under ``~/.cache/pr2_assembly/furniture_bench-0.1/files/`` (``PR2_ASSEMBLY_FURNITURE_BENCH``
overrides the folder). :func:`furniture_bench_source` reads one model (:mod:`.fb_files`, no code
of the package is imported) and returns its parts in the z-up assembled frame:

- part 0's frame is the assembled frame; part k sits at ``assembled_rel_poses[(0, k)]``, or at a
  chain ``(0, j) @ (j, k)`` when only ``(j, k)`` is given;
- alternatives (alike parts share a list of slots) are assigned so that no two parts take the same
  slot: a depth-first search over the parts in index order, alternatives in file order (the first
  complete assignment; deterministic);
- the model stands as its part 0 lies on FurnitureBench's table at the start of its task
  (``reset_ori`` in ``config.py``): FurnitureBench assembles the other parts onto part 0, which
  stays put. Part 0's up there is turned to our z by the shortest rotation (+y, the tables' and
  the chair's, is +90 deg about x; the lamp stands on its base at -y, the round table's top lies
  flat at +z, the cabinet's body on its back), then the model is scaled by ``scale`` about the
  origin (meshes and positions alike);
- part 0 is marked as the part that stays (``SourcePart.stays``): make_task's base, unless
  ``--base`` names another (the lamp's hood, larger than its base and with as many contacts,
  was taken for the base, and the lamp was built on its head).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.authoring.assembled_source import SourcePart
from pr2_assembly.authoring.fb_files import (
    asset_files,
    read_model_file,
    reset_rotation,
    rotation_order,
    urdf_mesh,
)
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.task import load_mesh

VERSION = "0.1"
MODELS = ("cabinet", "chair", "desk", "drawer", "lamp", "round_table", "square_table", "stool")
SLOT_TOLERANCE_M = 1e-3  # two alternatives whose frames are this close are one slot
Y_UP_TO_Z_UP = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
TABLE_UP = np.array([0.0, 0.0, -1.0])  # FurnitureBench's table frame: z points into the table


def files_root() -> Path:
    """Folder holding ``furniture_bench/`` as extracted by ``tools/fetch_furniture_bench.sh``."""
    override = os.environ.get("PR2_ASSEMBLY_FURNITURE_BENCH")
    base = Path(override) if override else _cache_base() / f"furniture_bench-{VERSION}"
    return base / "files"


def _cache_base() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pr2_assembly"


def _package(root: Path | None) -> Path:
    package = (root or files_root()) / "furniture_bench"
    if not (package / "config.py").is_file():
        raise TaskFileError(str(package), None, "FurnitureBench files missing: run `make setup`")
    return package


def relative_slots(poses: dict, count: int, file: str) -> dict[int, list[np.ndarray]]:
    """``{k: [4x4 of part k in part 0's frame]}`` for k = 1..count-1, chains composed."""
    slots: dict[int, list[np.ndarray]] = {0: [np.eye(4)]}
    pending = dict(poses)
    while pending:
        ready = [(a, b) for a, b in pending if a in slots]
        if not ready:
            problem = f"pairs {sorted(pending)} do not chain to part 0"
            raise TaskFileError(file, "assembled_rel_poses", problem)
        for a, b in ready:
            slots[b] = [base @ rel for base in slots[a][:1] for rel in pending.pop((a, b))]
    missing = sorted(set(range(count)) - set(slots))
    if missing:
        raise TaskFileError(file, "assembled_rel_poses", f"no assembled pose for parts {missing}")
    return slots


def assign_slots(slots: dict[int, list[np.ndarray]]) -> dict[int, np.ndarray]:
    """One alternative a part such that no two parts' frames coincide (depth-first, index order)."""
    order = sorted(slots)

    def search(k: int, chosen: list):
        if k == len(order):
            return chosen
        for pose in slots[order[k]]:
            if all(np.linalg.norm(pose[:3, 3] - other[:3, 3]) > SLOT_TOLERANCE_M for other in chosen):
                found = search(k + 1, [*chosen, pose])
                if found is not None:
                    return found
        return None

    chosen = search(0, [])
    if chosen is None:
        raise TaskFileError("assembled_rel_poses", None, "no assignment puts every part in its own slot")
    return dict(zip(order, chosen))


def furniture_bench_source(model: str, scale: float = 1.0, root: Path | None = None) -> list[SourcePart]:
    """The parts of FurnitureBench ``model`` (one of :data:`MODELS`), z-up, scaled, in index order.

    Raises
    ------
    TaskFileError
        Unknown model, files missing (``make setup`` fetches them) or a pose file not of the
        shapes :mod:`.fb_files` reads.
    """
    if model not in MODELS:
        problem = f"unknown model {model!r} (one of {', '.join(MODELS)})"
        raise TaskFileError("--furniture-bench", None, problem)
    if not scale > 0.0:
        raise TaskFileError("--scale", None, f"expected a positive factor, got {scale}")
    package = _package(root)
    file = package / "furniture" / f"{model}.py"
    order = rotation_order(package / "utils" / "pose.py")
    conf, parts, poses = read_model_file(file, order)
    assets = asset_files(package / "config.py", conf)
    up_turn = model_up_turn(package / "config.py", conf, parts[0], order)
    chosen = assign_slots(relative_slots(poses, len(parts), str(file)))
    scaling = np.diag([scale, scale, scale, 1.0])
    out = []
    for index in sorted(parts):
        key = parts[index]
        if key not in assets:
            raise TaskFileError(str(package / "config.py"), f"furniture.{conf}.{key}.asset_file", "missing")
        mesh_file = urdf_mesh(package / "assets" / assets[key], package / "assets")
        mesh = load_mesh(mesh_file, f"{model}.{key}")
        frame = scaling @ up_turn @ chosen[index]
        out.append(_part(mesh_file.stem, mesh, frame, scale, stays=index == 0))
    return out


def model_up_turn(config_py: Path, conf: str, base_key: str, order: str) -> np.ndarray:
    """4x4 rotation turning part 0's up at its reset pose to z, the shortest way round."""
    return shortest_turn(reset_rotation(config_py, conf, base_key, order).T @ TABLE_UP)


def shortest_turn(up: np.ndarray) -> np.ndarray:
    """4x4 rotation by the smallest angle that turns direction ``up`` (3,) to +z."""
    up = np.asarray(up, dtype=float) / np.linalg.norm(up)
    axis, cos = np.cross(up, [0.0, 0.0, 1.0]), float(up[2])
    turn = np.eye(4)
    if np.linalg.norm(axis) < 1e-9:  # already up, or straight down: half a turn about x
        turn[:3, :3] = np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])
        return turn
    axis /= np.linalg.norm(axis)
    turn[:3, :3] = trimesh.transformations.rotation_matrix(np.arccos(np.clip(cos, -1, 1)), axis)[:3, :3]
    return np.round(turn, 12) + 0.0  # axis-aligned ups give exact 0 / +-1 entries


def _part(name: str, mesh: trimesh.Trimesh, frame: np.ndarray, scale: float, stays: bool) -> SourcePart:
    """The part with its mesh scaled in its own frame, its frame rigid (rotation kept, position
    scaled); ``stays``: part 0, onto which FurnitureBench assembles the others."""
    rigid = frame.copy()
    rigid[:3, :3] /= scale
    return SourcePart(name, mesh.copy().apply_scale(scale), rigid, stays=stays)
