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


def _limit_memory():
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
        preexec_fn=_limit_memory,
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


# ----------------------------------------------------------------------------- work limits


def random_strip(count: int, seed: int) -> np.ndarray:
    """``count`` triangles (N, 3, 3) of a strip through random points: each shares an edge with
    the next, so it is no soup, but its surface is a tangle that CoACD cuts for a long time."""
    points = np.random.default_rng(seed).uniform(-0.03, 0.03, (count + 2, 3))
    return np.stack([points[:-2], points[1:-1], points[2:]], axis=1).astype("<f4")


def test_a_decomposition_past_its_deadline_is_killed_and_names_the_part(world_copy, monkeypatch, tmp_path):
    import multiprocessing

    from pr2_assembly.model import solids

    folder, data, save = world_copy("three_blocks")
    binary_stl(folder / "meshes" / "strip.stl", random_strip(600, seed=7))
    data["parts"][0]["mesh"] = "meshes/strip.stl"
    monkeypatch.setattr(solids, "COACD_DEADLINE_S", 0.3)
    monkeypatch.setenv("PR2_ASSEMBLY_CACHE", str(tmp_path / "cache"))  # nothing decomposed before
    start = time.monotonic()
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    assert time.monotonic() - start < 5.0
    message = str(info.value)
    assert message.startswith("meshes/strip.stl: parts[block_a].mesh: convex decomposition of a "), message
    assert message.endswith("-triangle piece ran past 0.3 s") and info.value.code == ErrorCode.INVALID_MESH
    assert multiprocessing.active_children() == []  # the child is killed and reaped


def test_the_decomposition_runs_in_a_child_and_returns_its_pieces(monkeypatch):
    """CoACD itself is patched (the fork inherits the patch): its pieces come back unchanged,
    computed in another process."""
    import os

    import coacd

    from pr2_assembly.model import solids

    def fake_coacd(mesh, **options):
        assert options["seed"] == solids.COACD_SEED and options["threshold"] == solids.COACD_THRESHOLD
        corners = np.asarray(mesh.vertices)[:4] + os.getpid()  # marks the process that ran it
        return [(corners, np.array([[0, 1, 2], [0, 2, 3]]))]

    monkeypatch.setattr(coacd, "run_coacd", fake_coacd)
    vertices = np.random.default_rng(3).uniform(size=(8, 3))
    parts = solids._coacd_within_deadline(vertices, np.array([[0, 1, 2]] * 4))
    ((corners, faces),) = parts
    assert faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    child_pid = corners[0, 0] - vertices[0, 0]
    assert round(child_pid) != os.getpid()
    np.testing.assert_allclose(corners - round(child_pid), vertices[:4], atol=1e-9)


@pytest.mark.parametrize("spec", ["worlds/three\x00blocks", "worlds/\nthree_blocks"])
def test_a_task_folder_name_with_a_control_character_is_one_line(spec):
    from pr2_assembly.model import resolve_task_folder

    for load in (resolve_task_folder, load_task):
        with pytest.raises(TaskFileError, match=r"^task_dir: control character") as info:
            load(spec)
        assert "\n" not in str(info.value)


def _alias_bomb_text() -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]
    return "\n".join(lines) + "\nparts: *a8\n"


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        (_alias_bomb_text(), r"expands to [\d,]+ values \(aliases\)"),
        ('parts:\n- {name: "leg\\0", mesh: leg.stl, pose: [0, 0, 0, 0, 0, 0]}\n', r"control character"),
        ("parts:\n- {name: leg, mesh: leg.stl, pose: [1e308, 0, 0, 0, 0, 0]}\n", r"1e\+308 is beyond"),
    ],
)
def test_make_task_refuses_a_hostile_assembled_yaml_and_writes_nothing(tmp_path, source, expected):
    (tmp_path / "model.yaml").write_text(source)
    binary_stl(tmp_path / "leg.stl", block_triangles())
    out = tmp_path / "out"
    code = "import sys; from pr2_assembly.cli.make_task import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run(
        [sys.executable, "-c", code, "--assembled", str(tmp_path / "model.yaml"), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limit_memory,
    )
    assert run.returncode == 1 and "Traceback" not in run.stderr, run.stderr[-2000:]
    assert len(run.stderr.splitlines()) == 1 and re.search(expected, run.stderr), run.stderr
    assert not out.exists()


@pytest.mark.parametrize("case", ["goal_1e308", "no_parts"])  # segfaulted; a 43-line traceback
def test_assemble_refuses_a_hostile_folder_before_writing_anything(hostile_folders, tmp_path, case):
    """assemble's exit for unusable input is 2 (README; 1 is a run that failed)."""
    out = tmp_path / "out"
    code = "import sys; from pr2_assembly.cli.assemble import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run(
        [sys.executable, "-c", code, "--task", str(hostile_folders[case]), "--out", str(out), "--no-images"],
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=_limit_memory,
    )
    assert run.returncode == 2 and "Traceback" not in run.stderr, run.stderr[-2000:]
    errors = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and re.search(CASES[case][1], errors[0]), run.stderr
    assert not out.exists()


# ----------------------------------------------------------------------------- busy nodes


def test_a_call_beyond_the_queue_is_answered_busy_at_once_and_the_gate_reopens():
    """1 running + 1 queued: a third call gets BUSY without waiting; once both end, calls run."""
    import threading

    from pr2_assembly.srv import PlanTaskResponse

    from pr2_assembly.ros.responses import CallGate, service_handler

    release, started = threading.Event(), threading.Semaphore(0)

    def plan(request):
        started.release()
        release.wait(10.0)
        return PlanTaskResponse(success=True, message="planned")

    handle = service_handler(PlanTaskResponse, CallGate(max_active=1, max_queued=1))(plan)
    answers = []
    threads = [threading.Thread(target=lambda: answers.append(handle(None))) for _ in range(2)]
    for thread in threads:
        thread.start()
    assert started.acquire(timeout=5.0)  # one runs, the other waits for its slot
    start = time.monotonic()
    busy = handle(None)
    assert time.monotonic() - start < 0.5
    assert (
        not busy.success and busy.error_code == ErrorCode.BUSY and busy.message.startswith("busy: 1 call(s)")
    )
    release.set()
    for thread in threads:
        thread.join(5.0)
    assert [a.success for a in answers] == [True, True]
    assert handle(None).success
