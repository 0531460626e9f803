"""Property-based fuzzing of the front door (issue 23 item 13): task.yaml structures, mesh bytes
(STL ASCII and binary, OBJ, PLY ASCII and binary) and MSL folders, mutated in their headers,
counts and numbers. The invariant: a valid load, or one :class:`AssemblyError` line; never any
other exception, and each example within 5 s (Hypothesis' deadline).

Not collected by pytest itself (no ``test_`` prefix): ``test_fuzz_front_door.py`` runs it in a
child limited to 1 GiB, so that a memory blow-up is a MemoryError here, not a swapped machine.
``HYPOTHESIS_PROFILE=ci`` (the default) is derandomized, with 2,000 examples in all;
``HYPOTHESIS_PROFILE=fuzz`` (``make fuzz``) runs ten times as many from random seeds.
"""

from __future__ import annotations

import copy
import math
import os
import shutil
import struct

import numpy as np
import pytest
import trimesh
import yaml
from conftest import WORLDS
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pr2_assembly.model import load_task
from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.model.task import Task, load_mesh

_COMMON = {
    "deadline": 5000,  # ms: the bound for one input, generous on a loaded machine
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
}
settings.register_profile("ci", derandomize=True, **_COMMON)
settings.register_profile("fuzz", derandomize=False, **_COMMON)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)
SCALE = 10 if PROFILE == "fuzz" else 1


def check_outcome(load):
    """Run ``load()``: a result, or an AssemblyError of one line; anything else fails the test."""
    try:
        result = load()
    except AssemblyError as exc:
        message = str(exc)
        assert message and "\n" not in message and len(message) < 2000, repr(message)
        event("refused")
        return None
    event("loaded")
    return result


# ----------------------------------------------------------------------------- numbers, values

NASTY_FLOATS = st.sampled_from([0.0, -0.0, 1e-300, 1e30, -1e30, 1e308, -1e308, math.inf, -math.inf, math.nan])
NUMBERS = st.one_of(
    st.floats(-2.0, 2.0),
    NASTY_FLOATS,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.integers(-(2**70), 2**70),
)
TEXT = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=12)
SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, TEXT)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=7) | st.dictionaries(TEXT, inner, max_size=4),
    max_leaves=16,
)


# ----------------------------------------------------------------------------- task.yaml

BASE = yaml.safe_load((WORLDS / "three_blocks" / "task.yaml").read_text())
KEYS = ["name", "mesh", "initial", "goal", "pose", "width", "arm", "density", "mass", "grasps", "parts"]
KEYS += ["obstacles", "workspace", "robot", "base_pose", "torso_height", "lower", "upper", "z"]
KEYS += ["surfaces", "parking_lot", "limits", "max_triangles_per_mesh", "gravity", "overlaps"]
KEYS += ["connections", "fasten", "contact_tolerance_m", "grasp_pairs"]


@st.composite
def mutated_task(draw):
    """three_blocks' task.yaml with 1-4 mutations: a value replaced, a key dropped or added."""
    holder = {"root": copy.deepcopy(BASE)}  # so that the whole document can be replaced too
    for _ in range(draw(st.integers(1, 4))):
        node, key = _pick(draw, holder)
        action = draw(st.sampled_from(["replace", "number", "number", "leaf", "leaf", "drop", "add"]))
        if action == "leaf":  # a number deep in a pose, a bound or a width: the structure stays
            node, key = _pick(draw, holder, to_leaf=True)
        if node is holder:
            action = "replace"  # the whole document: only replaced, never dropped
        if action == "drop" and isinstance(node, dict):
            node.pop(key, None)
        elif action == "add" and isinstance(node, dict):
            node[draw(st.sampled_from(KEYS) | TEXT)] = draw(VALUES)
        elif action in ("number", "leaf"):
            node[key] = draw(NUMBERS)
        else:
            node[key] = draw(VALUES | st.sampled_from(["meshes/block.stl", "../x.stl", "meshes"]))
    return holder["root"]


def _pick(draw, holder, to_leaf: bool = False):
    """A (container, key) pair found by walking down from the top, 0-6 levels (to a scalar)."""
    node, key = holder, "root"
    for _ in range(12 if to_leaf else draw(st.integers(0, 6))):
        child = node[key]
        if isinstance(child, dict) and child:
            node, key = child, draw(st.sampled_from(sorted(child, key=str)))
        elif isinstance(child, list) and child:
            node, key = child, draw(st.integers(0, len(child) - 1))
        else:
            break
    return node, key


@pytest.fixture(scope="module")
def yaml_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz_yaml") / "task"
    shutil.copytree(WORLDS / "three_blocks", folder)
    return folder


@settings(max_examples=650 * SCALE)
@given(
    data=mutated_task(),
    raw_edit=st.one_of(st.none(), st.none(), st.tuples(st.integers(0, 4000), st.binary(max_size=6))),
)
def test_task_yaml(yaml_folder, data, raw_edit):
    text = yaml.safe_dump(data).encode()
    if raw_edit is not None:
        at, junk = raw_edit
        text = text[:at] + junk + text[at:]
    (yaml_folder / "task.yaml").write_bytes(text)
    result = check_outcome(lambda: load_task(yaml_folder))
    assert result is None or isinstance(result, Task)


# ----------------------------------------------------------------------------- mesh bytes

BOX = trimesh.creation.box((0.04, 0.05, 0.06))
COORDS = st.one_of(st.floats(-0.05, 0.05), NASTY_FLOATS)


@st.composite
def corners(draw, count: int):
    """(count, 3) corners: the box's, some replaced by fuzzed numbers."""
    points = np.array(BOX.vertices, dtype=float)[np.arange(count) % len(BOX.vertices)]
    for _ in range(draw(st.integers(0, 4))):
        points[draw(st.integers(0, count - 1)), draw(st.integers(0, 2))] = draw(COORDS)
    return points


@st.composite
def stl_binary(draw):
    faces = draw(st.integers(0, 30))
    triangles = draw(corners(faces * 3)).reshape(-1, 3, 3) if faces else np.zeros((0, 3, 3))
    stated = draw(
        st.sampled_from([faces, faces + 1, max(faces - 1, 0), 2**32 - 1]) | st.integers(0, 2**32 - 1)
    )
    record = np.zeros(faces, dtype=[("n", "<f4", 3), ("p", "<f4", (3, 3)), ("a", "<u2")])
    with np.errstate(over="ignore", invalid="ignore"):
        record["p"] = triangles
    body = record.tobytes()[: draw(st.integers(0, max(len(record.tobytes()), 0)))]
    return ".stl", draw(st.sampled_from([b"solid x", b"binary"])).ljust(80) + struct.pack("<I", stated) + body


@st.composite
def stl_ascii(draw):
    faces = draw(st.integers(0, 20))
    points = draw(corners(max(faces * 3, 1)))
    lines = ["solid fuzz"]
    for k in range(faces):
        lines += ["facet normal 0 0 1", "outer loop"]
        lines += ["vertex " + " ".join(repr(float(v)) for v in points[3 * k + j]) for j in range(3)]
        lines += ["endloop", "endfacet"]
    lines.append("endsolid fuzz")
    return ".stl", _mutate_lines(draw, lines)


@st.composite
def obj_text(draw):
    points = draw(corners(8))
    lines = ["v " + " ".join(repr(float(v)) for v in p) for p in points]
    index = st.integers(-10, 12)
    for a, b, c in BOX.faces:
        lines.append(f"f {a + 1} {b + 1} {c + 1}")
    for _ in range(draw(st.integers(0, 3))):
        lines.append("f " + " ".join(str(draw(index)) for _ in range(draw(st.integers(1, 5)))))
    return ".obj", _mutate_lines(draw, lines)


@st.composite
def ply_file(draw):
    points = draw(corners(8))
    binary = draw(st.booleans())
    vertices = draw(st.sampled_from([8, 7, 9, 0, 10**9]))
    faces = draw(st.sampled_from([12, 11, 13, 0, 4 * 10**9]))
    kind = draw(st.sampled_from(["float", "double", "int", "uchar"]))
    header = [
        "ply",
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
        f"element vertex {vertices}",
        *(f"property {kind} {axis}" for axis in "xyz"),
        f"element face {faces}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    if binary:
        body = np.asarray(points, "<f4").tobytes()
        body += b"".join(struct.pack("<B3i", 3, *f) for f in BOX.faces.tolist())
        return ".ply", _mutate_lines(draw, header) + body[: draw(st.integers(0, len(body)))]
    rows = [" ".join(repr(float(v)) for v in p) for p in points]
    rows += [f"3 {a} {b} {c}" for a, b, c in BOX.faces]
    return ".ply", _mutate_lines(draw, header + rows)


def _mutate_lines(draw, lines: list[str]) -> bytes:
    """Join ``lines``, then drop, duplicate or garble a few of them."""
    lines = list(lines)
    for _ in range(draw(st.integers(0, 3))):
        if not lines:
            break
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["drop", "repeat", "garble", "number"]))
        if action == "drop":
            lines.pop(k)
        elif action == "repeat":
            lines.insert(k, lines[k])
        elif action == "garble":
            lines[k] = draw(TEXT)
        else:
            lines[k] = f"{lines[k].split(' ')[0]} {draw(NUMBERS)!r}"
    return ("\n".join(lines) + "\n").encode("utf-8", "replace")


@pytest.fixture(scope="module")
def mesh_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_mesh")


@settings(max_examples=950 * SCALE)
@given(mesh=st.one_of(stl_binary(), stl_ascii(), obj_text(), ply_file()), tail=st.binary(max_size=8))
def test_mesh_bytes(mesh_folder, mesh, tail):
    suffix, data = mesh
    path = mesh_folder / f"part{suffix}"
    path.write_bytes(data + tail)
    result = check_outcome(lambda: load_mesh(path, "parts[p].mesh", mesh_folder, max_triangles=1000))
    assert result is None or (isinstance(result, trimesh.Trimesh) and np.all(np.isfinite(result.vertices)))


# ----------------------------------------------------------------------------- MSL folders

CLASS_FILES = ["Model3DRigid", "GeomPQP3DRigid", "Holonomic", "Model3DRigidMulti", "GeomPQP3DRigidMulti"]
CLASS_FILES += ["Model2DRigidCar", "GeomPQP2DRigid", "ModelDeltaT"]


@st.composite
def msl_vector(draw, length: int = 6):
    values = [draw(st.floats(-1.0, 1.0)) for _ in range(length)]
    for _ in range(draw(st.integers(0, 2))):
        values[draw(st.integers(0, length - 1))] = draw(NUMBERS)
    count = draw(st.sampled_from([length, length - 1, length + 1, 0, -3]))
    return (f"{count} " + " ".join(repr(v) for v in values) + "\n").encode()


@st.composite
def msl_triangles(draw, centre: float):
    cube = BOX.triangles + centre
    lines = [" ".join(f"({x!r},{y!r},{z!r})" for x, y, z in tri) for tri in cube.tolist()]
    return _mutate_lines(draw, lines)


@st.composite
def msl_folder_files(draw):
    files = {name: b"" for name in draw(st.lists(st.sampled_from(CLASS_FILES), max_size=4, unique=True))}
    if draw(st.booleans()):
        files["GeomDim"] = draw(st.sampled_from([b"3\n", b"2\n", b"x\n", b""]))
    files["Robot"] = draw(msl_triangles(0.0))
    if draw(st.booleans()):
        files["Obst"] = draw(msl_triangles(1.0))
    files["InitialState"] = draw(msl_vector())
    files["GoalState"] = draw(msl_vector())
    if draw(st.booleans()):
        files["LowerState"] = draw(msl_vector())
        files["UpperState"] = draw(msl_vector())
    if draw(st.booleans()):
        files["PlannerDeltaT"] = draw(st.sampled_from([b"0.01\n", b"0\n", b"-1\n", b"nan\n", b"1 2\n", b""]))
    return files


@pytest.fixture(scope="module")
def msl_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz_msl")


@settings(max_examples=250 * SCALE)
@given(files=msl_folder_files())
def test_msl_folder(msl_folder, files):
    for old in msl_folder.iterdir():
        old.unlink()
    for name, data in files.items():
        (msl_folder / name).write_bytes(data)
    result = check_outcome(lambda: load_task(msl_folder))
    assert result is None or isinstance(result, Task)


@settings(max_examples=150 * SCALE)
@given(mesh=st.one_of(stl_binary(), stl_ascii(), obj_text(), ply_file()), x=st.floats(0.3, 0.7))
def test_mesh_bytes_as_an_obstacle(yaml_folder, mesh, x):
    """A fuzzed mesh through the whole load: decomposition, FCL world, penetration checks."""
    suffix, data = mesh
    (yaml_folder / "meshes" / f"fuzz{suffix}").write_bytes(data)
    task = copy.deepcopy(BASE)
    task["obstacles"].append({"name": "fuzz", "mesh": f"meshes/fuzz{suffix}", "pose": [x, 0.5, 0.6, 0, 0, 0]})
    (yaml_folder / "task.yaml").write_text(yaml.safe_dump(task))
    result = check_outcome(lambda: load_task(yaml_folder))
    assert result is None or isinstance(result, Task)
