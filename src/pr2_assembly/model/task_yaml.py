"""Read ``task.yaml`` into a :class:`pr2_assembly.model.task.Task` (field-by-field validation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pr2_assembly.model import safe_yaml
from pr2_assembly.model.connections import read_contacts
from pr2_assembly.model.errors import AssemblyError, ErrorCode, TaskFileError
from pr2_assembly.model.input_limits import MAX_LENGTH_M, check_text, short_repr
from pr2_assembly.model.solids import solid_centre_of_mass, solid_volume
from pr2_assembly.model.squeeze_hold import read_squeezes
from pr2_assembly.model.task import (
    ARM_CHOICES,
    DEFAULT_DENSITY,
    MAX_PUSH_M,
    MAX_TRIANGLES_PER_MESH,
    Grasp,
    Obstacle,
    ParkingLot,
    Part,
    Push,
    RobotSetup,
    Surface,
    Task,
    check_keys,
    load_mesh,
    read_number,
    read_pose,
    read_vector,
    resolve_inside,
)

FILE = "task.yaml"
TOP_KEYS = {
    "name",
    "robot",
    "workspace",
    "parking_lot",
    "surfaces",
    "obstacles",
    "parts",
    "limits",
    "gravity",
}
TOP_KEYS |= {"contact_tolerance_m", "overlaps", "connections", "fasten"}
LIMIT_KEYS = {"max_triangles_per_mesh"}
PART_KEYS = {"name", "mesh", "initial", "goal", "mass", "density", "grasps", "grasp_pairs", "push"}
PART_KEYS |= {"squeezes"}  # two closed grippers on opposite faces (model.squeeze_hold)
PUSH_KEYS = {"direction", "distance_m"}
GRASP_KEYS = {"name", "arm", "pose", "width"}
MAX_NAME_CHARS = 200


def load(root: Path) -> Task:
    """Parse ``root/task.yaml`` (safe loader) and the meshes it names."""
    data = safe_yaml.load_file(root / FILE)
    file = str(root / FILE)
    check_keys(data, TOP_KEYS, {"name", "robot", "parts"}, file, "task")
    meshes = _mesh_reader(root, _max_triangles(data.get("limits", {}), file))
    if not _list(data, "parts", file):
        raise TaskFileError(file, "parts", "no parts: a task needs at least one part to assemble")
    parts = [_part(meshes, file, p, i) for i, p in enumerate(_list(data, "parts", file))]
    obstacles = [_obstacle(meshes, file, o, i) for i, o in enumerate(_list(data, "obstacles", file))]
    for kind, items in (("parts", parts), ("obstacles", obstacles)):
        _check_unique([x.name for x in items], file, kind)
    _check_unique([x.name for x in parts + obstacles], file, "parts/obstacles")
    robot = _robot(data["robot"], file)
    return Task(
        name=_task_name(data["name"], file),
        root=root,
        parts=tuple(parts),
        obstacles=tuple(obstacles),
        parking_lot=_parking_lot(data.get("parking_lot"), file),
        robot=robot,
        contacts=read_contacts(data, {p.name for p in parts}, file),
        surfaces=_surfaces(_list(data, "surfaces", file), file),
        **({"workspace": _workspace(data["workspace"], file)} if "workspace" in data else {}),
        gravity=_gravity(data.get("gravity"), robot, file),
    )


def _task_name(value, file: str) -> str:
    """The task's name: a string (or a number, as YAML reads ``name: 2024``) of up to 200 characters."""
    text = short_repr(value, quote=False) if isinstance(value, (int, float)) else value
    if isinstance(value, bool) or not isinstance(text, str) or not text.strip() or len(text) > MAX_NAME_CHARS:
        problem = f"expected a name of 1 to {MAX_NAME_CHARS} characters, got {short_repr(value)}"
        raise TaskFileError(file, "name", problem)
    return check_text(text, file, "name")


def _max_triangles(limits, file: str) -> int:
    check_keys(limits, LIMIT_KEYS, set(), file, "limits")
    value = limits.get("max_triangles_per_mesh", MAX_TRIANGLES_PER_MESH)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        problem = f"expected a positive integer, got {value!r}"
        raise TaskFileError(file, "limits.max_triangles_per_mesh", problem)
    return value


def _mesh_reader(root: Path, max_triangles: int):
    """``read(relative, file, field) -> (mesh, path relative to root)``, inside the task folder."""

    def read(relative, file: str, field_name: str):
        path = resolve_inside(root, relative, file, field_name)
        mesh = load_mesh(path, field_name, root, max_triangles)
        return mesh, str(path.relative_to(root.resolve()))

    return read


def _list(data: dict, key: str, file: str, where: str = "") -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise TaskFileError(
            file, f"{where}.{key}" if where else key, f"expected a list, got {short_repr(value)}"
        )
    return value


def _check_unique(names: list[str], file: str, field_name: str) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise TaskFileError(file, field_name, f"duplicate name {name!r}")
        seen.add(name)


def _name(item: dict, file: str, where: str) -> str:
    name = item.get("name")
    if not isinstance(name, str) or not name or "/" in name or " " in name or len(name) > MAX_NAME_CHARS:
        raise TaskFileError(file, f"{where}.name", f"expected a plain name, got {short_repr(name)}")
    return check_text(name, file, f"{where}.name")


def _part(meshes, file: str, item, index: int) -> Part:
    where = f"parts[{index}]"
    check_keys(item, PART_KEYS, {"name", "mesh", "initial", "goal"}, file, where)
    name = _name(item, file, where)
    where = f"parts[{name}]"
    mesh, mesh_file = meshes(item["mesh"], file, f"{where}.mesh")
    try:
        mesh.center_mass = solid_centre_of_mass(mesh)  # an open mesh's own is its surface's
        mass = _mass(item, mesh, file, where)
    except TaskFileError:
        raise
    except AssemblyError as exc:  # the decomposition's work limit: name the part's mesh
        if exc.code == ErrorCode.TIMEOUT:  # make_task's --time-limit: it names the stage
            raise
        raise TaskFileError(mesh_file, f"{where}.mesh", str(exc), exc.code) from None
    listed = _list(item, "grasps", file, where)
    grasps = tuple(_grasp(file, g, f"{where}.grasps[{i}]") for i, g in enumerate(listed))
    _check_unique([g.name for g in grasps], file, f"{where}.grasps")
    return Part(
        name=name,
        mesh=mesh,
        mesh_file=mesh_file,
        initial=read_pose(item["initial"], file, f"{where}.initial"),
        goal=read_pose(item["goal"], file, f"{where}.goal"),
        mass=mass,
        grasps=grasps,
        grasp_pairs=_grasp_pairs(item.get("grasp_pairs", []), grasps, file, where),
        push=_push(item["push"], file, f"{where}.push") if "push" in item else None,
        squeezes=read_squeezes(item.get("squeezes", []), {g.name for g in grasps}, file, where),
    )


def _push(item, file: str, where: str) -> Push:
    """``push: {direction: [x, y, z], distance_m}``: a unit direction, 0 < distance <= MAX_PUSH_M."""
    check_keys(item, PUSH_KEYS, PUSH_KEYS, file, where)
    direction = read_vector(item["direction"], 3, file, f"{where}.direction")
    if abs(float(np.linalg.norm(direction)) - 1.0) > 1e-3:
        got = short_repr(item["direction"])
        raise TaskFileError(file, f"{where}.direction", f"expected a unit vector, got {got}")
    distance = read_number(item["distance_m"], file, f"{where}.distance_m", limit=MAX_PUSH_M)
    return Push(direction / np.linalg.norm(direction), distance)


def _mass(item: dict, mesh, file: str, where: str) -> float:
    if "mass" in item and "density" in item:
        raise TaskFileError(file, f"{where}.mass", "give mass or density, not both")
    if "mass" in item:
        return read_number(item["mass"], file, f"{where}.mass")
    density = read_number(item.get("density", DEFAULT_DENSITY), file, f"{where}.density")
    return density * solid_volume(mesh)


def _grasp(file: str, item, where: str) -> Grasp:
    check_keys(item, GRASP_KEYS, {"name", "pose", "width"}, file, where)
    arm = item.get("arm", "any")
    if arm not in ARM_CHOICES:
        raise TaskFileError(file, f"{where}.arm", f"expected one of {ARM_CHOICES}, got {arm!r}")
    return Grasp(
        name=_name(item, file, where),
        arm=arm,
        tool_in_part=read_pose(item["pose"], file, f"{where}.pose"),
        width=read_number(item["width"], file, f"{where}.width"),
    )


def _grasp_pairs(value, grasps, file: str, where: str) -> tuple[tuple[str, str], ...]:
    names = {g.name for g in grasps}
    pairs = []
    for i, pair in enumerate(value if isinstance(value, list) else [value]):
        field_name = f"{where}.grasp_pairs[{i}]"
        if (
            not isinstance(pair, list)
            or len(pair) != 2
            or not all(isinstance(g, str) and g in names for g in pair)
        ):
            raise TaskFileError(
                file, field_name, f"expected [right_grasp, left_grasp] of this part, got {pair!r}"
            )
        pairs.append((pair[0], pair[1]))
    return tuple(pairs)


def _obstacle(meshes, file: str, item, index: int) -> Obstacle:
    where = f"obstacles[{index}]"
    check_keys(item, {"name", "mesh", "pose"}, {"name", "mesh", "pose"}, file, where)
    name = _name(item, file, where)
    where = f"obstacles[{name}]"
    mesh, mesh_file = meshes(item["mesh"], file, f"{where}.mesh")
    return Obstacle(
        name=name,
        mesh=mesh,
        mesh_file=mesh_file,
        pose=read_pose(item["pose"], file, f"{where}.pose"),
    )


def _robot(item, file: str) -> RobotSetup | None:
    """The PR2 setup, or None for ``robot: none`` (a free-flying task: object paths only)."""
    if item is None or (isinstance(item, str) and item.lower() == "none"):
        return None
    check_keys(item, {"base_pose", "torso_height"}, {"base_pose", "torso_height"}, file, "robot")
    torso = read_number(item["torso_height"], file, "robot.torso_height", positive=False)
    if not 0.0115 <= torso <= 0.325:  # torso_lift_joint soft limits
        raise TaskFileError(file, "robot.torso_height", f"{torso} outside the soft limits [0.0115, 0.325]")
    return RobotSetup(base_pose=read_pose(item["base_pose"], file, "robot.base_pose"), torso_height=torso)


def _gravity(value, robot: RobotSetup | None, file: str) -> bool:
    """Whether parts must stay supported: always with the PR2; without it, only when asked."""
    if value is None:
        return robot is not None
    if not isinstance(value, bool):
        raise TaskFileError(file, "gravity", f"expected true or false, got {value!r}")
    if robot is not None and not value:
        raise TaskFileError(file, "gravity", "the PR2 works under gravity; false needs robot: none")
    return value


def _parking_lot(item, file: str) -> ParkingLot | None:
    if item is None:
        return None
    check_keys(item, {"lower", "upper", "z"}, {"lower", "upper", "z"}, file, "parking_lot")
    lower = read_vector(item["lower"], 2, file, "parking_lot.lower")
    upper = read_vector(item["upper"], 2, file, "parking_lot.upper")
    if np.any(upper <= lower):
        raise TaskFileError(file, "parking_lot.upper", "must exceed parking_lot.lower in x and y")
    z = read_number(item["z"], file, "parking_lot.z", positive=False, limit=MAX_LENGTH_M)
    return ParkingLot(tuple(lower), tuple(upper), z)


def _surfaces(items: list, file: str) -> tuple[Surface, ...]:
    """``surfaces: [{name, lower: [x, y], upper: [x, y], z}]``: the tops parts lie on (m)."""
    surfaces = []
    for index, item in enumerate(items):
        where = f"surfaces[{index}]"
        check_keys(item, {"name", "lower", "upper", "z"}, {"name", "lower", "upper", "z"}, file, where)
        name = _name(item, file, where)
        where = f"surfaces[{name}]"
        lower = read_vector(item["lower"], 2, file, f"{where}.lower")
        upper = read_vector(item["upper"], 2, file, f"{where}.upper")
        if np.any(upper <= lower):
            raise TaskFileError(file, f"{where}.upper", f"must exceed {where}.lower in x and y")
        z = read_number(item["z"], file, f"{where}.z", positive=False, limit=MAX_LENGTH_M)
        surfaces.append(Surface(name, tuple(lower.tolist()), tuple(upper.tolist()), z))
    _check_unique([s.name for s in surfaces], file, "surfaces")
    return tuple(surfaces)


def _workspace(item, file: str) -> tuple[np.ndarray, np.ndarray]:
    check_keys(item, {"lower", "upper"}, {"lower", "upper"}, file, "workspace")
    lower = read_vector(item["lower"], 3, file, "workspace.lower")
    upper = read_vector(item["upper"], 3, file, "workspace.upper")
    if np.any(upper <= lower):
        raise TaskFileError(file, "workspace.upper", "must exceed workspace.lower")
    return lower, upper
