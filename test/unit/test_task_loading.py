"""Task folders: every world loads; every broken input gives one line naming the file and field."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from conftest import WORLD_NAMES, WORLDS
from world_meaning import assert_same_world

from pr2_assembly.cli import validate_task
from pr2_assembly.model import load_task, msl_format
from pr2_assembly.model.errors import ErrorCode, TaskFileError
from pr2_assembly.model.geometry import pose_from_xyzrpy, xyzrpy_from_pose
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.model.task import GRIPPER_MAX_OPENING_M, Obstacle
from pr2_assembly.scenes import WORLDS as BUILDERS


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_every_world_loads_and_is_physically_sane(name):
    task = load_task(WORLDS / name)
    assert task.parts and any(p.needs_move for p in task.parts)
    for part in task.parts:
        assert part.mass > 0 and solid_volume(part.mesh) > 0  # open CAD meshes bound a solid too
        assert all(g.width <= GRIPPER_MAX_OPENING_M for g in part.grasps)
        assert part.grasps or not part.needs_move  # every moving part can be grasped
        resting_on = part.initial[2, 3] - part.initial[:3, :3].dot(part.mesh.vertices.T)[2].ptp() / 2
        assert resting_on > -1e-6  # nothing starts below the floor


def test_committed_worlds_match_their_builders(tmp_path):
    for name, builder in BUILDERS.items():
        fresh = builder().write(tmp_path / name)
        assert_same_world(fresh, WORLDS / name, with_name=True)  # by meaning (world_meaning.py)
        for a, b in zip(load_task(fresh).parts, load_task(WORLDS / name).parts):
            assert np.allclose(a.mesh.bounds, b.mesh.bounds, atol=1e-6)


def test_pose_convention_is_fixed_axis_rz_ry_rx():
    alpha, beta, gamma = 0.3, -0.2, 1.1
    pose = pose_from_xyzrpy([1, 2, 3, alpha, beta, gamma])

    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        return {
            "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
        }[axis]

    assert np.allclose(pose[:3, :3], rot("z", gamma) @ rot("y", beta) @ rot("x", alpha))
    assert np.allclose(xyzrpy_from_pose(pose), [1, 2, 3, alpha, beta, gamma])


def _set(data, path, value):
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value


BROKEN = [
    # (edit path, new value, expected field text in the message, error code)
    (("parts", 0, "initial"), [0.5, 0.0, 0.7, 0.0, 0.0], "parts[block_a].initial", ErrorCode.INVALID_INPUT),
    (("parts", 0, "goal", 2), float("nan"), "parts[block_a].goal", ErrorCode.INVALID_POSE),
    (("parts", 0, "initial", 0), "far", "parts[block_a].initial", ErrorCode.INVALID_INPUT),
    (("parts", 0, "mesh"), "meshes/missing.stl", "parts[block_a].mesh", ErrorCode.FILE_NOT_FOUND),
    (("parts", 0, "mesh"), "../../etc/passwd", "parts[block_a].mesh", ErrorCode.INVALID_INPUT),
    (("parts", 0, "colour"), "red", "parts[0].colour", ErrorCode.INVALID_INPUT),
    (("parts", 1, "name"), "block_a", "parts", ErrorCode.INVALID_INPUT),
    (("parts", 0, "grasps", 0, "width"), 0.12, "parts[block_a].grasps[top_y].width", ErrorCode.INVALID_INPUT),
    (("parts", 0, "grasps", 0, "arm"), "third", "parts[block_a].grasps[0].arm", ErrorCode.INVALID_INPUT),
    (("parts", 0, "density"), -5, "parts[block_a].density", ErrorCode.INVALID_INPUT),
    (
        ("parts", 1, "goal"),
        [0.58, 0.0, 0.63, 0, 0, 0],
        "].goal: block_a and block_b interpenetrate by 4",
        ErrorCode.COLLISION_IN_INPUT,
    ),
    (
        ("parts", 1, "initial"),
        [0.48, -0.30, 0.625, 0, 0, 0],
        "parts[block_a].initial",
        ErrorCode.COLLISION_IN_INPUT,
    ),
    (
        ("parts", 0, "initial"),
        [0.48, -0.30, 0.60, 0, 0, 0],
        "parts[block_a].initial",
        ErrorCode.COLLISION_IN_INPUT,
    ),
    (("robot", "torso_height"), 0.5, "robot.torso_height", ErrorCode.INVALID_INPUT),
    (("robot",), KeyError, "task.robot", ErrorCode.INVALID_INPUT),
    (
        ("parking_lot",),
        {"lower": [0.5, 0.5], "upper": [0.4, 0.6], "z": 0.6},
        "parking_lot.upper",
        ErrorCode.INVALID_INPUT,
    ),
    (("parts", 0, "initial"), [5.0, 0.0, 0.625, 0, 0, 0], "parts[block_a].initial", ErrorCode.INVALID_POSE),
    (("surfaces",), {"name": "t"}, "surfaces", ErrorCode.INVALID_INPUT),
    (
        ("surfaces",),
        [{"name": "t", "lower": [0, 0], "upper": [1, 1]}],
        "surfaces[0].z",
        ErrorCode.INVALID_INPUT,
    ),
    (
        ("surfaces",),
        [{"name": "t", "lower": [1, 0], "upper": [0.5, 1], "z": 0.6}],
        "surfaces[t].upper",
        ErrorCode.INVALID_INPUT,
    ),
    (
        ("surfaces",),
        [{"name": "t", "lower": [0, 0], "upper": [1, 1], "z": 0.6}] * 2,
        "surfaces",
        ErrorCode.INVALID_INPUT,
    ),
]


def test_surfaces_are_optional_and_name_the_top_under_a_part(world_copy):
    _, data, save = world_copy("three_blocks")
    assert load_task(save()).surfaces == ()  # every existing world loads unchanged
    data["surfaces"] = [{"name": "parts_table", "lower": [0.3, -0.6], "upper": [1.1, 0.6], "z": 0.6}]
    task = load_task(save())
    assert [s.name for s in task.surfaces] == ["parts_table"]
    assert task.surface_at(task.parts[0].initial[:3, 3]) == "parts_table"
    assert task.surface_at([3.0, 0.0, 0.6]) == ""


@pytest.mark.parametrize(("path", "value", "field", "code"), BROKEN)
def test_broken_task_yaml_names_file_and_field(world_copy, path, value, field, code):
    _, data, save = world_copy("three_blocks")
    _set(data, path, value)
    with pytest.raises(TaskFileError) as info:
        load_task(save())
    message = str(info.value)
    assert "\n" not in message
    assert field in message and "task.yaml" in message, message
    assert info.value.code == code, message


def test_not_yaml_and_missing_folder(world_copy, tmp_path):
    folder, _, _ = world_copy("three_blocks")
    (folder / "task.yaml").write_text("parts: [unclosed\n")
    with pytest.raises(TaskFileError, match=r"task\.yaml.*not valid YAML"):
        load_task(folder)
    with pytest.raises(TaskFileError, match="task folder not found") as info:
        load_task(tmp_path / "nowhere")
    assert info.value.code == ErrorCode.FILE_NOT_FOUND


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"", "empty mesh|unreadable"),
        (b"solid x\nendsolid x\n", "empty mesh|unreadable"),
        (b"\x00garbage\x01" * 9, "unreadable|empty"),
    ],
)
def test_broken_mesh_files(world_copy, content, problem):
    folder, _, _ = world_copy("three_blocks")
    (folder / "meshes" / "block.stl").write_bytes(content)
    with pytest.raises(TaskFileError, match=problem) as info:
        load_task(folder)
    assert "block.stl" in str(info.value) and "parts[block_a].mesh" in str(info.value)


def test_flat_mesh_is_degenerate(world_copy):
    folder, _, _ = world_copy("three_blocks")
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], faces=[[0, 1, 2]])
    flat.export(folder / "meshes" / "block.stl")
    with pytest.raises(TaskFileError, match="degenerate"):
        load_task(folder)


def test_msl_folder_round_trip(tmp_path):
    task = load_task(WORLDS / "three_blocks")
    msl_format.write_folder(task, tmp_path / "msl")
    assert (tmp_path / "msl" / "Obst").read_text().startswith("(")
    assert (tmp_path / "msl" / "InitialState").read_text().startswith("18 ")  # MSL: one 6n state
    assert (tmp_path / "msl" / "NumBodies").read_text().split() == ["3"]
    loaded = load_task(tmp_path / "msl")
    assert len(loaded.parts) == len(task.parts) and loaded.free_flying and not loaded.gravity
    for a, b in zip(task.parts, loaded.parts):
        assert np.allclose(a.initial, b.initial, atol=1e-5) and np.allclose(a.goal, b.goal, atol=1e-5)
        assert np.isclose(a.mesh.volume, b.mesh.volume, rtol=1e-4)
    assert all(np.allclose(a, b) for a, b in zip(loaded.workspace, task.workspace))


def _msl_single(folder, scale=40.0):
    """An MSL 3D rigid problem as MSL ships it: one Robot, states of tens of units, bounds files."""
    task = load_task(WORLDS / "three_blocks")
    part = task.parts[0]
    mesh = part.mesh.copy().apply_scale(scale)
    wall = Obstacle("wall", trimesh.creation.box((2.0, 60.0, 60.0)), "", pose_from_xyzrpy([0, 0, 0, 0, 0, 0]))
    moved = replace(part, mesh=mesh, initial=pose_from_xyzrpy([-20, -20, -20, 0, 0, 0]))
    moved = replace(moved, goal=pose_from_xyzrpy([20, 20, 20, 0.5, 0, 0]))
    bounds = (np.full(3, -50.0), np.full(3, 50.0))
    msl_task = replace(task, parts=(moved,), obstacles=(wall,), workspace=bounds)
    msl_format.write_folder(msl_task, folder, step=0.5)
    return folder


def test_msl_folder_with_msl_names_and_units(tmp_path):
    folder = _msl_single(tmp_path / "msl")
    names = {p.name for p in folder.iterdir()}
    assert {"Robot", "Obst", "InitialState", "GoalState", "LowerState", "UpperState"} <= names
    assert {"PlannerDeltaT", "Model3DRigid", "GeomPQP3DRigid", "Holonomic"} <= names
    assert {"GeomDim", "GapError", "GlobalCameraPosition", "RRTConCon.gz", "README", "ModelDeltaT"} <= names
    (folder / "LowerWorld").write_text("3 -45 -50 -50\n")  # MSL's rendering box: not the planner's
    (folder / "UpperWorld").write_text("3 50 50 45\n")
    task = load_task(folder)
    assert [p.name for p in task.parts] == ["part0"] and task.robot is None and task.step_m == 0.5
    assert np.allclose(task.workspace[0], -50) and np.allclose(task.workspace[1], 50)
    assert task.unit == "" and task.length_text(0.11217) == "0.1122"
    assert np.allclose(task.parts[0].goal[:3, 3], [20, 20, 20])
    assert validate_task.main([str(folder)]) == 0


def test_msl_dynamic_state_is_cut_to_the_pose_with_a_warning(tmp_path, caplog):
    folder = _msl_single(tmp_path / "msl")
    (folder / "InitialState").write_text("12 -20 -20 -20 0 0 0 1 2 3 0 0 0\n")
    task = load_task(folder)
    assert np.allclose(task.parts[0].initial[:3, 3], [-20, -20, -20])
    assert any("InitialState" in r.message and "first 6" in r.message for r in caplog.records)


def test_msl_paper_naming_still_loads(tmp_path):
    folder = _msl_single(tmp_path / "msl")
    (folder / "Robot").rename(folder / "Robot0")
    (folder / "InitialState").rename(folder / "Qinit0")
    (folder / "GoalState").rename(folder / "Qgoal0")
    assert np.allclose(load_task(folder).parts[0].initial[:3, 3], [-20, -20, -20])


def test_msl_multi_body_states_per_body_files_still_load(tmp_path):
    msl_format.write_folder(load_task(WORLDS / "three_blocks"), tmp_path)
    for name in ("InitialState", "GoalState"):
        values = (tmp_path / name).read_text().split()[1:]
        (tmp_path / name).unlink()
        for k in range(3):
            (tmp_path / f"{name}{k}").write_text("6 " + " ".join(values[6 * k : 6 * k + 6]) + "\n")
    task = load_task(tmp_path)
    goal = (tmp_path / "GoalState2").read_text().split()[1:4]
    assert np.allclose(task.parts[2].goal[:3, 3], np.array(goal, dtype=float))


@pytest.mark.parametrize(
    ("file", "content", "field"),
    [
        ("InitialState", "3 1 2 3\n", "InitialState: vector"),
        ("GoalState", "18 0 0 nan" + " 0" * 15 + "\n", "GoalState: vector"),
        ("Robot0", "(0,0,0) (1,0,0)\n", "Robot0: line 1"),
        ("PlannerDeltaT", "-1\n", "PlannerDeltaT: value"),
        ("UpperState", "18" + " -9 -9 -9 0 0 0" * 3 + "\n", "UpperState: vector: must exceed LowerState"),
        ("Model2DRigid", "", "Model2DRigid: MSL model Model2DRigid is a 2D or point model"),
        ("Model3DRigidChain", "", "Model3DRigidChain: MSL model Model3DRigidChain is a kinematic chain"),
        ("NumBodies", "4\n", "NumBodies: value: 4 bodies, but Robot3 is missing"),
        ("NumBodies", "two\n", "NumBodies: value: expected one positive integer"),
        ("CollisionPairs", "2 0 1\n2 0 3\n", "CollisionPairs: pair 2: bodies 0 and 3"),
        ("CollisionPairs", "0 1\n", "CollisionPairs: pair 1: expected '2 i j'"),
    ],
)
def test_broken_msl_files(tmp_path, file, content, field):
    msl_format.write_folder(load_task(WORLDS / "three_blocks"), tmp_path)
    (tmp_path / file).write_text(content)
    with pytest.raises(TaskFileError) as info:
        load_task(tmp_path)
    assert field in str(info.value) and "task.yaml" not in str(info.value)
    assert "\n" not in str(info.value)


def test_msl_state_outside_the_bounds_names_the_msl_files(tmp_path):
    folder = _msl_single(tmp_path / "msl")
    (folder / "GoalState").write_text("6 70 0 0 0 0 0\n")
    with pytest.raises(TaskFileError) as info:
        load_task(folder)
    message = str(info.value)
    assert message.startswith("GoalState: parts[part0].goal") and "LowerState/UpperState" in message


def test_robot_none_in_task_yaml(world_copy):
    _, data, save = world_copy("three_blocks")
    data["robot"] = "none"
    task = load_task(save())
    assert task.free_flying and not task.gravity
    data["gravity"] = True
    assert load_task(save()).gravity
    data["gravity"] = "yes"
    with pytest.raises(TaskFileError, match="gravity"):
        load_task(save())


def test_validate_task_cli(capsys, world_copy):
    assert validate_task.main([str(WORLDS / "table")]) == 0
    out = capsys.readouterr().out
    assert "task table: 6 parts" in out and "leg_far_right" in out and "workspace" in out
    _, data, save = world_copy("three_blocks")
    data["parts"][0]["goal"][0] = float("inf")
    assert validate_task.main([str(save())]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "parts[block_a].goal" in err[0]


def _msl_multi(folder):
    """Three blocks as MSL's Model3DRigidMulti folder, with every file MSL's folders hold."""
    msl_format.write_folder(load_task(WORLDS / "three_blocks"), folder)
    (folder / "StateDim").write_text("18\n")  # chain-model files: never read for rigid bodies
    (folder / "StateIndices").write_text("1 2 3\n")
    (folder / "DH").write_text("4 0 0 0 0\n")
    return folder


def test_msl_multi_folder_with_every_file_loads(tmp_path):
    folder = _msl_multi(tmp_path / "msl")
    names = {p.name for p in folder.iterdir()}
    expected = {"Model3DRigidMulti", "GeomPQP3DRigidMulti", "GeomDim", "Holonomic", "RRTConCon.gz"}
    assert expected | {"NumBodies", "CollisionPairs", "GapError", "GlobalCameraPosition", "README"} <= names
    task = load_task(folder)
    assert [p.name for p in task.parts] == ["part0", "part1", "part2"] and task.unit == ""
    assert task.collision_pairs == {("part0", "part1"), ("part0", "part2"), ("part1", "part2")}
    assert task.step_m == 1.0  # no PlannerDeltaT: MSL's default


def test_msl_collision_pairs_decide_which_bodies_collide(tmp_path):
    folder = _msl_multi(tmp_path / "msl")
    states = (folder / "InitialState").read_text().split()
    states[7:13] = states[1:7]  # body 1 starts where body 0 does
    (folder / "InitialState").write_text(" ".join(states) + "\n")
    (folder / "CollisionPairs").write_text("2 1 2\n")  # 0 and 1 pass through each other
    task = load_task(folder)
    assert not task.collides("part0", "part1") and task.collides("part2", "part1")
    (folder / "CollisionPairs").write_text("2 1 0\n")
    with pytest.raises(TaskFileError, match=r"part0 and part1 interpenetrate by [0-9.]+ \(measured\)"):
        load_task(folder)
    (folder / "CollisionPairs").unlink()  # MSL: no file, no body-body checks
    assert load_task(folder).collision_pairs == frozenset()


def test_msl_multi_needs_num_bodies(tmp_path):
    folder = _msl_multi(tmp_path / "msl")
    (folder / "NumBodies").unlink()
    with pytest.raises(TaskFileError, match=r"^NumBodies: file not found"):
        load_task(folder)


def test_msl_missing_states_take_msl_defaults(tmp_path):
    folder = _msl_single(tmp_path / "msl")
    (folder / "InitialState").write_text("6 -20 -20 -20 0 0 0\n")
    (folder / "GoalState").unlink()
    (folder / "LowerState").write_text("6 20 20 20 0 0 0\n")  # MSL's GoalState default: LowerState
    (folder / "UpperState").write_text("6 50 50 50 6.28 6.28 6.28\n")
    with pytest.raises(TaskFileError, match="outside the workspace"):  # -20 is below LowerState
        load_task(folder)
    (folder / "InitialState").unlink()  # MSL's default: the middle of the bounds
    task = load_task(folder)
    assert np.allclose(task.parts[0].initial[:3, 3], 35) and np.allclose(task.parts[0].goal[:3, 3], 20)
