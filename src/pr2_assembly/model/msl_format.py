"""Motion Strategy Library (MSL) problem folders, as MSL ships them, loaded as free-flying tasks.

What each file is, for MSL and here: ``docs/msl.md`` (file formats in
:mod:`pr2_assembly.model.msl_files`). In short:

``Robot`` / ``Robot0..Robot<n-1>`` and ``Obst``
    Triangles of the moving bodies (their own frames) and of the obstacles (world frame).
``InitialState`` / ``GoalState``
    ``6 x y z alpha beta gamma`` (``R = Rz(gamma) Ry(beta) Rx(alpha)``), ``6n`` numbers for
    ``Model3DRigidMulti``. MSL's defaults when missing: the middle of the state bounds and
    ``LowerState``.
``LowerState`` / ``UpperState``
    State bounds; their translation part bounds the planning (MSL's default is all zeros, so
    without them the scene's box grown by the body is used).
``PlannerDeltaT``
    The planner's step (MSL's default 1.0): here the largest motion of any point of a body
    between two collision checks, in problem units.
``NumBodies`` / ``CollisionPairs`` (``Model3DRigidMulti``)
    The number of bodies (MSL requires it) and the body pairs checked against each other
    (``2 i j`` each; none when missing): bodies of other pairs pass through each other.
Class files (``Model3DRigid``, ``GeomPQP3DRigid``...) are empty; only the model class can
refuse a folder (2D, car, dynamics, chain), in one line. Every other parameter file
(``GeomDim``, ``Holonomic``, ``ModelDeltaT``, ``GapError``, camera and world-view files, saved
graphs such as ``RRTConCon.gz``, chain files ``StateDim``/``StateIndices``/``DH``, ``README``)
is ignored: none changes a 3D rigid-body problem's geometry.

Several bodies are planned one after the other, in ``k`` order (a path of the ``6n`` state
that moves one body at a time). The paper's naming (``Qinit<k>`` / ``Qgoal<k>``,
``InitialState<k>``) still loads. The task has no robot, no gravity and no unit
(``Task.unit`` is empty); a ``task.yaml`` in the folder wins over the MSL files.
"""

from __future__ import annotations

import gzip
import logging
import re
from pathlib import Path

import numpy as np
import trimesh

from pr2_assembly.model import msl_files
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.geometry import pose_from_xyzrpy, xyzrpy_from_pose
from pr2_assembly.model.task import DEFAULT_DENSITY, Obstacle, Part, Task

_LOG = logging.getLogger(__name__)
_ROBOT = re.compile(r"Robot(\d*)")
STATE_NAMES = {"initial": ("InitialState", "Qinit"), "goal": ("GoalState", "Qgoal")}
DEFAULT_TORSO_M = 0.2  # torso_lift_joint of the paper's setup (MSL folders have no robot; bench ik uses it)


MULTI = "Model3DRigidMulti"
DEFAULT_STEP = 1.0  # MSL: READ_PARAMETER_OR_DEFAULT(PlannerDeltaT, 1.0)


def looks_like_msl(root: Path) -> bool:
    """True when ``root`` holds MSL robot files and a state or a model class file."""
    has_state = any(root.glob("InitialState*")) or any(root.glob("Qinit*"))
    return bool(_suffixes(root)) and (has_state or any(root.glob("Model*")))


def _suffixes(root: Path) -> list[str]:
    """Body suffixes of the ``Robot<k>`` files, in numeric order ('' for a single ``Robot``)."""
    found = [m.group(1) for p in root.iterdir() if p.is_file() and (m := _ROBOT.fullmatch(p.name))]
    return sorted(found, key=lambda s: (len(s), s))


def _bodies(root: Path, model: str | None) -> list[str]:
    """Body suffixes: MSL's ``Robot0..Robot<n-1>`` with ``NumBodies`` n for Model3DRigidMulti."""
    if model != MULTI:
        return [""] if model and (root / "Robot").is_file() else _suffixes(root)
    if not (root / "NumBodies").is_file():
        raise TaskFileError("NumBodies", None, f"file not found ({MULTI} needs it)", ErrorCode.FILE_NOT_FOUND)
    bodies = msl_files.read_count(root / "NumBodies")
    count = next(k for k in range(bodies + 1) if k == bodies or not (root / f"Robot{k}").is_file())
    if count != bodies:
        raise TaskFileError("NumBodies", "value", f"{bodies} bodies, but Robot{count} is missing")
    return [str(k) for k in range(bodies)]


def _state_file(root: Path, state: str, suffix: str) -> Path | None:
    for name in STATE_NAMES[state]:
        if (root / f"{name}{suffix}").is_file():
            return root / f"{name}{suffix}"
    return None


def _default_state(root: Path, state: str, bodies: int) -> tuple[list[np.ndarray], list[str]]:
    """MSL's default state: the middle of the state bounds (initial) or ``LowerState`` (goal)."""
    name = STATE_NAMES[state][0]
    if not ((root / "LowerState").is_file() and (root / "UpperState").is_file()):
        why = "file not found (nor LowerState/UpperState for MSL's default)"
        raise TaskFileError(name, None, why, ErrorCode.FILE_NOT_FOUND)
    size = msl_files.POSE_LENGTH * bodies
    low, high = (msl_files.read_msl_vector(root / n, size)[:size] for n in ("LowerState", "UpperState"))
    values = 0.5 * (low + high) if state == "initial" else low
    poses = [values[k : k + msl_files.POSE_LENGTH] for k in range(0, size, msl_files.POSE_LENGTH)]
    source = "LowerState/UpperState" if state == "initial" else "LowerState"
    return poses, [f"{source} (MSL's default {name})"] * bodies


def _states(root: Path, state: str, suffixes: list[str]) -> tuple[list[np.ndarray], list[str]]:
    """Pose vectors (6,) of every body and the file each came from."""
    shared = root / STATE_NAMES[state][0]
    files = [_state_file(root, state, s) for s in suffixes]
    if shared.is_file() and (len(suffixes) > 1 or not all(files)):  # MSL's naming: 6 n numbers
        return msl_files.read_states(shared, len(suffixes)), [shared.name] * len(suffixes)
    if all(files):
        return [msl_files.read_state(f) for f in files], [f.name for f in files]
    if not any(files):
        return _default_state(root, state, len(suffixes))
    missing = f"{STATE_NAMES[state][0]}{suffixes[files.index(None)]}"
    raise TaskFileError(str(root), missing, "file not found", ErrorCode.FILE_NOT_FOUND)


def _parts(root: Path, suffixes: list[str], files: dict) -> list[Part]:
    initial, initial_files = _states(root, "initial", suffixes)
    goal, goal_files = _states(root, "goal", suffixes)
    parts = []
    for k, suffix in enumerate(suffixes):
        mesh = msl_files.read_triangles(root / f"Robot{suffix}")
        name = f"part{suffix or '0'}"
        files[f"parts[{name}].initial"], files[f"parts[{name}].goal"] = initial_files[k], goal_files[k]
        volume = abs(mesh.volume) if mesh.is_volume else mesh.convex_hull.volume
        parts.append(
            Part(
                name=name,
                mesh=mesh,
                mesh_file=f"Robot{suffix}",
                initial=pose_from_xyzrpy(initial[k]),
                goal=pose_from_xyzrpy(goal[k]),
                mass=DEFAULT_DENSITY * volume,  # unused without a robot; problem units
            )
        )
    return parts


def _workspace(root: Path, parts: list[Part], obstacles: list[Obstacle], files: dict):
    """Translation bounds from LowerState/UpperState; else the scene's box grown by the body.

    ``LowerWorld`` / ``UpperWorld`` are MSL's rendering box (``Scene``), not the planner's: ignored.
    """
    state = msl_files.read_bounds(root, "LowerState", "UpperState")
    if state is not None:
        files["workspace"] = "LowerState/UpperState"
        return state
    points = [p.initial[:3, 3] for p in parts] + [p.goal[:3, 3] for p in parts]
    points += [np.asarray(o.mesh.vertices) for o in obstacles]
    points = np.vstack([np.atleast_2d(p) for p in points])
    reach = max(float(np.max(np.linalg.norm(p.mesh.vertices, axis=1))) for p in parts)
    files["workspace"] = "Robot*/Obst (no LowerState/UpperState)"
    return points.min(axis=0) - reach, points.max(axis=0) + reach


def _collision_pairs(root: Path, model: str | None, parts: list[Part]) -> frozenset | None:
    """Part-name pairs that collide with each other (None: every pair, outside MSL's multi model)."""
    if model != MULTI:
        return None
    path = root / "CollisionPairs"
    pairs = msl_files.read_collision_pairs(path, len(parts)) if path.is_file() else frozenset()
    return frozenset((parts[i].name, parts[j].name) for i, j in pairs)


def _step(root: Path) -> float:
    path = root / "PlannerDeltaT"
    return msl_files.read_scalar(path) if path.is_file() else DEFAULT_STEP


def load(root: Path) -> Task:
    """Load an MSL problem folder as a free-flying task (see the module docstring)."""
    model = msl_files.model_class(root)
    if not (root / "Holonomic").is_file():
        _LOG.info("%s: no Holonomic file; a 3D rigid body is planned holonomically anyway", root)
    files: dict = {}
    parts = _parts(root, _bodies(root, model), files)
    obstacles = []
    if (root / "Obst").is_file():
        obstacles.append(Obstacle("Obst", msl_files.read_triangles(root / "Obst"), "Obst", np.eye(4)))
    workspace = _workspace(root, parts, obstacles, files)
    pairs = _collision_pairs(root, model, parts)
    return Task(
        root.name, root, tuple(parts), tuple(obstacles), None, None, workspace, False, _step(root), files,
        unit="", collision_pairs=pairs,
    )  # fmt: skip


# ----------------------------------------------------------------------------- writing


def _write_triangles(path: Path, mesh: trimesh.Trimesh) -> None:
    lines = [" ".join("({:.6f},{:.6f},{:.6f})".format(*v) for v in tri) for tri in mesh.triangles]
    path.write_text("\n".join(lines) + "\n")


def _vector(values) -> str:
    return f"{len(values)} " + " ".join(f"{v:.6f}" for v in values) + "\n"


SHIPPED = {  # parameter files MSL's 3D rigid folders hold beside the problem (none changes it)
    "GeomDim": "3\n",
    "ModelDeltaT": "1\n",
    "README": "A 3D rigid-body problem for the Motion Strategy Library.\n",
}


def write_folder(task: Task, folder: Path, step: float | None = None, shipped: bool = True) -> Path:
    """Write ``task`` as an MSL 3D rigid-body problem folder (obstacles merged into ``Obst``).

    One part: ``Model3DRigid`` with ``Robot``, ``InitialState``, ``GoalState``; several:
    ``Model3DRigidMulti`` with ``Robot0..Robot<n-1>``, ``NumBodies``, one ``InitialState`` /
    ``GoalState`` of ``6 n`` numbers and ``CollisionPairs`` (the pairs ``task.collides``).
    ``step`` (else ``task.step_m``) goes to ``PlannerDeltaT``; with neither, the folder has no
    ``PlannerDeltaT`` and reads back with MSL's default 1.0. ``shipped``: also the parameter
    files MSL's folders hold (``GeomDim``, ``GapError``, the camera and world box, a saved
    ``RRTConCon.gz`` graph...), as a user's folder would. Returns ``folder``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    if task.obstacles:
        obstacles = [o.mesh.copy().apply_transform(o.pose) for o in task.obstacles]
        _write_triangles(folder / "Obst", trimesh.util.concatenate(obstacles))
    several = len(task.parts) > 1
    for k, part in enumerate(task.parts):
        _write_triangles(folder / f"Robot{k if several else ''}", part.mesh)
    for name, state in (("InitialState", "initial"), ("GoalState", "goal")):
        poses = [xyzrpy_from_pose(getattr(p, state)) for p in task.parts]
        (folder / name).write_text(_vector(np.concatenate(poses)))
    bodies = len(task.parts)
    lower, upper = task.workspace
    (folder / "LowerState").write_text(_vector(np.tile([*lower, 0.0, 0.0, 0.0], bodies)))
    (folder / "UpperState").write_text(_vector(np.tile([*upper, 2 * np.pi, 2 * np.pi, 2 * np.pi], bodies)))
    multi = "Multi" if several else ""
    for flag in (f"Model3DRigid{multi}", f"GeomPQP3DRigid{multi}", "Holonomic"):
        (folder / flag).write_text("")
    if several:
        (folder / "NumBodies").write_text(f"{bodies}\n")
        names = [p.name for p in task.parts]
        pairs = [
            (i, j) for i in range(bodies) for j in range(i + 1, bodies) if task.collides(names[i], names[j])
        ]
        (folder / "CollisionPairs").write_text("".join(f"2 {i} {j}\n" for i, j in pairs))
    step = task.step_m if step is None else step
    if step is not None:
        (folder / "PlannerDeltaT").write_text(f"{step:.6g}\n")
    if shipped:
        _write_shipped(folder, task, bodies)
    return folder


def _write_shipped(folder: Path, task: Task, bodies: int) -> None:
    """MSL's other parameter files, with MSL-like values (the reader ignores every one)."""
    for name, text in SHIPPED.items():
        (folder / name).write_text(text)
    lower, upper = task.workspace
    (folder / "GapError").write_text(_vector(np.ones(6 * bodies)))
    (folder / "LowerWorld").write_text(_vector(lower))
    (folder / "UpperWorld").write_text(_vector(upper))
    camera = [(lower[0] + upper[0]) / 2, (lower[1] + upper[1]) / 2, upper[2] + (upper[1] - lower[1]) * 1.28]
    (folder / "GlobalCameraPosition").write_text(_vector(camera))
    with gzip.open(folder / "RRTConCon.gz", "wt") as graph:  # MSL's saved search graph
        graph.write(_vector(xyzrpy_from_pose(task.parts[0].initial)))
