"""Hostile task folders (issue 23 items 5-10): each is refused at load in one line naming the file
and the field, by the library and by ``validate_task`` in a child limited to 1 GiB, with exit 1
and no traceback; nothing is parsed whole that the limits refuse."""

from __future__ import annotations

import re
import resource
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
import yaml

from pr2_assembly.model import load_task
from pr2_assembly.model import task as task_module
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.geometry import pose_from_xyzrpy

GIB = 1 << 30
STL_RECORD = np.dtype([("normal", "<f4", 3), ("points", "<f4", (3, 3)), ("attr", "<u2")])


def binary_stl(path, triangles: np.ndarray) -> None:
    """Write ``triangles`` (N, 3, 3) as a binary STL with a valid header."""
    data = np.zeros(len(triangles), dtype=STL_RECORD)
    data["points"] = triangles
    path.write_bytes(b"hostile".ljust(80) + np.uint32(len(triangles)).tobytes() + data.tobytes())


def block_triangles() -> np.ndarray:
    return trimesh.creation.box((0.05, 0.05, 0.05)).triangles.astype("<f4")


# ----------------------------------------------------------------------------- the cases
# Each edits a copy of three_blocks: (folder, data) -> None (data is saved as task.yaml after),
# or writes task.yaml itself and returns "raw".


def _goal_1e308(folder, data):
    data["parts"][0]["goal"][0] = 1e308


def _obstacle_1e308(folder, data):
    data["obstacles"][1]["pose"][2] = 1e308


def _workspace_1e308(folder, data):
    data["workspace"]["upper"][0] = 1e308


def _base_pose_1e308(folder, data):
    data["robot"]["base_pose"][1] = 1e308


def _angle_1e308(folder, data):
    data["parts"][1]["initial"][5] = 1e308


def _surface_z_1e308(folder, data):
    data["surfaces"] = [{"name": "top", "lower": [0.3, -0.6], "upper": [1.0, 0.6], "z": 1e308}]


def _parking_1e308(folder, data):
    data["parking_lot"] = {"lower": [0.3, -1e308], "upper": [1.0, 0.6], "z": 0.6}


def _vertex_1e30(folder, data):
    triangles = block_triangles()
    triangles[0, 0] = [1e30, 0.0, 0.0]
    binary_stl(folder / "meshes" / "block.stl", triangles)


def _no_parts(folder, data):
    data["parts"] = []


def _nul_in_mesh_path(folder, data):
    data["parts"][0]["mesh"] = "meshes/block\x00.stl"


def _escape_in_name(folder, data):
    data["parts"][0]["name"] = "block\x1b[31m"


def _alias_bomb(folder, data):
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]
    (folder / "task.yaml").write_text("\n".join(lines) + "\nname: *a8\nrobot: none\nparts: []\n")
    return "raw"


def _deep_nesting(folder, data):
    depth = 20_000
    (folder / "task.yaml").write_text(f"name: {'[' * depth}x{']' * depth}\nrobot: none\nparts: []\n")
    return "raw"


def _huge_yaml(folder, data):
    text = yaml.safe_dump(data) + "#" + "x" * (2 << 20) + "\n"
    (folder / "task.yaml").write_text(text)
    return "raw"


def _nan_stl(folder, data):
    triangles = block_triangles()
    triangles[:3, 1] = np.nan
    binary_stl(folder / "meshes" / "block.stl", triangles)


def _inf_obj(folder, data):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in box.vertices]
    lines[2] = "v inf 0.0 0.0"
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in box.faces]
    (folder / "meshes" / "ball.obj").write_text("\n".join(lines) + "\n")
    data["parts"][0]["mesh"] = "meshes/ball.obj"


def _nan_ply(folder, data):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    header = f"ply\nformat ascii 1.0\nelement vertex {len(box.vertices)}\nproperty float x\n"
    header += "property float y\nproperty float z\n"
    header += f"element face {len(box.faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    rows = [" ".join(map(repr, v)) for v in box.vertices.tolist()]
    rows[0] = "nan nan nan"
    rows += [f"3 {a} {b} {c}" for a, b, c in box.faces]
    (folder / "meshes" / "box.ply").write_text(header + "\n".join(rows) + "\n")
    data["obstacles"][1]["mesh"] = "meshes/box.ply"


ASCII_FACET = (
    b"facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\nvertex 0 0.01 0\nendloop\nendfacet\n"
)


def _big_ascii_stl(folder, data):
    """250,000 facets (22 MB), past the 200,000 default: refused while counting, unparsed."""
    (folder / "meshes" / "block.stl").write_bytes(b"solid big\n" + ASCII_FACET * 250_000 + b"endsolid big\n")


def _ply_header_lies(folder, data):
    (folder / "meshes" / "big.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nelement face 4000000000\nproperty list uchar int vertex_indices\nend_header\n"
        + b"\x00"
        * 36
    )
    data["parts"][0]["mesh"] = "meshes/big.ply"


def _random_soup(folder, data):
    rng = np.random.default_rng(23)
    binary_stl(folder / "meshes" / "block.stl", rng.uniform(-0.03, 0.03, (5000, 3, 3)).astype("<f4"))


def _cubes(count: int) -> np.ndarray:
    """``count`` separate 2 mm cubes on a grid (N * 12, 3, 3): closed components, no soup."""
    cube = trimesh.creation.box((0.002, 0.002, 0.002)).triangles
    grid = np.stack(np.meshgrid(*[np.arange(7)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)[:count]
    return (cube[None] + 0.004 * grid[:, None, None, :]).reshape(-1, 3, 3).astype("<f4")


def _many_closed_components(folder, data):
    binary_stl(folder / "meshes" / "block.stl", _cubes(300))


def _obstacle_of_many_components(folder, data):
    binary_stl(folder / "meshes" / "cubes.stl", _cubes(300))
    data["obstacles"].append({"name": "cubes", "mesh": "meshes/cubes.stl", "pose": [0.6, 0.5, 0.6, 0, 0, 0]})


CASES = {
    "goal_1e308": (_goal_1e308, r"task\.yaml: parts\[block_a\]\.goal: 1e\+308 is beyond the limit of 1000"),
    "obstacle_1e308": (_obstacle_1e308, r"task\.yaml: obstacles\[work_table\]\.pose: 1e\+308 is beyond"),
    "workspace_1e308": (_workspace_1e308, r"task\.yaml: workspace\.upper: 1e\+308 is beyond"),
    "base_pose_1e308": (_base_pose_1e308, r"task\.yaml: robot\.base_pose: 1e\+308 is beyond"),
    "angle_1e308": (_angle_1e308, r"task\.yaml: parts\[block_b\]\.initial: 1e\+308 is beyond"),
    "surface_z_1e308": (_surface_z_1e308, r"task\.yaml: surfaces\[top\]\.z: 1e\+308 is beyond"),
    "parking_1e308": (_parking_1e308, r"task\.yaml: parking_lot\.lower: 1e\+308 is beyond"),
    "vertex_1e30": (_vertex_1e30, r"meshes/block\.stl: parts\[block_a\]\.mesh vertex: 1e\+30 is beyond"),
    "no_parts": (_no_parts, r"task\.yaml: parts: no parts"),
    "nul_in_mesh_path": (_nul_in_mesh_path, r"task\.yaml: parts\[block_a\]\.mesh: control character '\\x00'"),
    "escape_in_name": (_escape_in_name, r"task\.yaml: parts\[0\]\.name: control character '\\x1b'"),
    "alias_bomb": (_alias_bomb, r"task\.yaml: expands to [\d,]+ values \(aliases\), more than the limit"),
    "deep_nesting": (_deep_nesting, r"task\.yaml: nested deeper than 64 levels"),
    "huge_yaml": (_huge_yaml, r"task\.yaml: [\d,]+ bytes, more than the limit of 1,048,576"),
    "nan_stl": (_nan_stl, r"meshes/block\.stl: parts\[block_a\]\.mesh: 3 of 36 vertices are NaN or inf"),
    "inf_obj": (_inf_obj, r"meshes/ball\.obj: parts\[block_a\]\.mesh: 1 of 8 vertices are NaN or inf"),
    "nan_ply": (_nan_ply, r"meshes/box\.ply: obstacles\[work_table\]\.mesh: 1 of 8 vertices are NaN or inf"),
    "big_ascii_stl": (
        _big_ascii_stl,
        r"meshes/block\.stl: parts\[block_a\]\.mesh: at least 20\d,\d{3} triangles, more than",
    ),
    "ply_header_lies": (
        _ply_header_lies,
        r"meshes/big\.ply: parts\[block_a\]\.mesh: 4,000,000,000 triangles",
    ),
    "many_closed_components": (
        _many_closed_components,
        r"meshes/block\.stl: parts\[block_a\]\.mesh: 300 closed components, more than the limit of 256",
    ),
    "obstacle_of_many_components": (
        _obstacle_of_many_components,
        r"meshes/cubes\.stl: obstacles\[cubes\]\.mesh: 300 closed components, more than the limit",
    ),
    "random_soup": (
        _random_soup,
        r"meshes/block\.stl: parts\[block_a\]\.mesh: 5,000 of 5,000 triangles share no edge",
    ),
}


@pytest.fixture(scope="module")
def hostile_folders(tmp_path_factory):
    """Every case as its own task folder: {case: folder}."""
    import shutil

    from conftest import WORLDS

    root = tmp_path_factory.mktemp("hostile")
    folders = {}
    for case, (edit, _pattern) in CASES.items():
        folder = root / case
        shutil.copytree(WORLDS / "three_blocks", folder)
        data = yaml.safe_load((folder / "task.yaml").read_text())
        if edit(folder, data) != "raw":
            (folder / "task.yaml").write_text(yaml.safe_dump(data))
        folders[case] = folder
    return folders


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_hostile_folder_is_refused_in_one_line(hostile_folders, case):
    with pytest.raises(TaskFileError) as info:
        load_task(hostile_folders[case])
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    # errors name the file relative to the task folder, or task.yaml by its path
    assert re.search(CASES[case][1], message), message


def test_an_ascii_stl_over_the_limit_is_never_parsed(hostile_folders, monkeypatch):
    def parse(*_args, **_kwargs):
        raise AssertionError("trimesh.load ran on a mesh the count refuses")

    monkeypatch.setattr(task_module.trimesh, "load", parse)
    for case in ("big_ascii_stl", "ply_header_lies"):
        with pytest.raises(TaskFileError, match="triangles, more than"):
            load_task(hostile_folders[case])


def limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (GIB, GIB))


def test_validate_task_refuses_every_case_in_a_1_gib_child(hostile_folders):
    """One child for all cases (startup is 1 s): each folder gives one ``error:`` line, exit 1."""
    folders = [str(hostile_folders[c]) for c in sorted(CASES)]
    code = "import sys; from pr2_assembly.cli.validate_task import main; sys.exit(main(sys.argv[1:]))"
    start = time.monotonic()
    run = subprocess.run(
        [sys.executable, "-c", code, *folders],
        capture_output=True,
        text=True,
        timeout=30 + 5 * len(folders),  # a guard against a hang, not a speed test
        preexec_fn=limit_memory,
    )
    lines = run.stderr.splitlines()
    assert run.returncode == 1 and run.stdout == "", run.stderr[-2000:]
    assert "Traceback" not in run.stderr and len(lines) == len(folders), run.stderr[-2000:]
    for case, line in zip(sorted(CASES), lines):
        assert line.startswith("error: ") and re.search(CASES[case][1], line), (case, line)
    assert time.monotonic() - start < 30 + 5 * len(folders)


def test_a_pose_within_the_limits_still_loads(world_copy):
    """999 m and 4 pi rad are allowed (the limits are 1 km and 4 pi); 1,000.5 m is not."""
    _, data, save = world_copy("three_blocks")
    data["workspace"]["upper"] = [999.0, 1.0, 1.6]
    data["parts"][0]["initial"][3] = 4.0 * np.pi  # a full turn twice: the same rotation
    task = load_task(save())
    expected = pose_from_xyzrpy([0.48, -0.3, 0.625, 0, 0, 0])
    np.testing.assert_allclose(task.part("block_a").initial, expected, atol=1e-9)
    data["workspace"]["upper"][0] = 1000.5
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    assert info.value.code == ErrorCode.INVALID_POSE


def test_aliases_that_share_a_list_still_load(world_copy):
    """yaml.safe_dump writes anchors for shared lists (the kit worlds hold some): they load."""
    folder, data, save = world_copy("three_blocks")
    shared = [0.0, 0.0, 0.01, 0.0, 1.570796306, 0.0]
    for part in data["parts"]:
        part["grasps"][0]["pose"] = shared
    save()
    assert "&id" in (folder / "task.yaml").read_text()
    task = load_task(folder)
    assert all(np.allclose(p.grasps[0].tool_in_part[:3, 3], [0, 0, 0.01]) for p in task.parts)


@pytest.fixture
def msl_copy(tmp_path):
    """three_blocks written as an MSL folder (Robot<k>, one InitialState of 6 numbers a body, ... Obst)."""
    from conftest import WORLDS

    from pr2_assembly.model.msl_format import write_folder

    return write_folder(load_task(WORLDS / "three_blocks"), tmp_path / "msl")


@pytest.mark.parametrize(
    ("file", "text", "expected"),
    [
        (
            "InitialState",
            "18 1e308 0 0.6 0 0 0 0.6 -0.3 0.6 0 0 0 0.5 0.3 0.6 0 0 0\n",
            r"^InitialState: vector: 1e\+308 is beyond the limit of 1e\+06",
        ),
        (
            "GoalState",
            "18 0.5 0 0.7 0 0 0 0.6 -0.3 0.7 0 100 0 0.5 0.3 0.7 0 0 0\n",
            r"^GoalState: vector: angle 100 rad is beyond",
        ),
        ("Robot2", "(1e30,0,0) (0,0.05,0) (0,0,0.05)\n", r"^Robot2: triangles vertex: 1e\+30 is beyond"),
        (
            "Obst",
            "(nan,0,0) (0,1,0) (0,0,1)\n(0,0,0) (1,0,0) (0,1,0)\n",
            r"^Obst: triangles: 1 of 6 vertices are NaN",
        ),
        ("Robot0", "\xff\xfe binary", r"^Robot0: not a text file"),
        ("NumBodies", "\xff\xfe binary", r"^NumBodies: not a text file"),
        ("CollisionPairs", "\xff\xfe binary", r"^CollisionPairs: not a text file"),
    ],
)
def test_a_hostile_msl_file_is_refused_in_one_line(msl_copy, file, text, expected):
    (msl_copy / file).write_bytes(text.encode("latin-1"))
    with pytest.raises(TaskFileError) as info:
        load_task(msl_copy)
    assert "\n" not in str(info.value) and re.search(expected, str(info.value)), str(info.value)


def test_an_msl_folder_far_out_in_its_own_units_still_loads(msl_copy):
    """MSL has no unit: 5,000 units away is allowed (the limit is 1e6), unlike 5 km in task.yaml."""
    for name in ("InitialState", "GoalState"):  # body 0's x, after the count
        values = (msl_copy / name).read_text().split()
        values[1] = str(float(values[1]) + 5000.0)
        (msl_copy / name).write_text(" ".join(values) + "\n")
    for name in ("LowerState", "UpperState"):
        values = (msl_copy / name).read_text().split()
        values[1] = str(float(values[1]) + (5000.0 if name == "UpperState" else 0.0))
        (msl_copy / name).write_text(" ".join(values) + "\n")
    task = load_task(msl_copy)
    assert task.part("part0").initial[0, 3] > 5000.0
