"""make_task: assembled models (as CAD exports them) become task folders the loader accepts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from conftest import WORLDS
from world_meaning import assert_same_world, read_world, world_differences

from pr2_assembly.authoring import PlacementError, make_task
from pr2_assembly.authoring.assembled_contacts import pair_contacts
from pr2_assembly.authoring.carry_sweep import LIFT_M, arm_sweep, carry_poses
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.cli.make_task import main as make_task_cli
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import AssemblyError
from pr2_assembly.model.geometry import pose_from_xyzrpy, rotation_angle
from pr2_assembly.robot.gripper import torso_pose

TABLE_TOP_Z = 0.60  # worlds/table's work surface


def _open(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh with its first two triangles dropped: a non-watertight export."""
    return trimesh.Trimesh(mesh.vertices, mesh.faces[2:], process=False)


def _side_table(folder):
    """A top (open mesh) with four legs touching it from below, one STL a part, assembled frame."""
    folder.mkdir()
    top = trimesh.creation.box((0.24, 0.24, 0.015))
    _open(top.apply_translation((0, 0, 0.12 + 0.0075))).export(folder / "top.stl")
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        leg = trimesh.creation.box((0.025, 0.025, 0.12)).apply_translation((sx * 0.09, sy * 0.09, 0.06))
        leg.export(folder / f"leg_{k + 1}.stl")
    return folder


@pytest.fixture(scope="module")
def side_table(tmp_path_factory):
    root = tmp_path_factory.mktemp("side_table")
    source = _side_table(root / "assembled")
    task, design = make_task(source, root / "task", seed=3)
    return root, task, design


def _lowest_z(part, pose):
    return float((part.mesh.vertices @ pose[:3, :3].T + pose[:3, 3])[:, 2].min())


def test_side_table_is_built_upside_down_on_its_fixed_top(side_table):
    _, task, design = side_table
    top = task.part("top")
    assert design.base == "top" and design.upside_down
    np.testing.assert_allclose(top.initial, top.goal)
    assert top.goal[2, 2] == pytest.approx(-1.0)  # turned over: its z axis points down
    for name in ("leg_1", "leg_2", "leg_3", "leg_4"):
        assert task.part(name).goal[2, 3] > top.goal[2, 3]  # legs stand on the upturned top


def test_parts_rest_exactly_on_the_surface_apart_and_in_reach(side_table):
    _, task, design = side_table
    assert design.surface.z == pytest.approx(TABLE_TOP_Z, abs=1e-4)  # the table mesh's own top
    boxes = []
    for part in task.parts:
        assert _lowest_z(part, part.initial) == pytest.approx(design.surface.z, abs=1e-9)
        points = part.mesh.vertices @ part.initial[:3, :3].T + part.initial[:3, 3]
        boxes.append((points[:, :2].min(axis=0), points[:, :2].max(axis=0)))
        if part.name != "top":
            assert part.grasps and {g.arm for g in part.grasps} <= {"left", "right", "any"}
            assert design.placed[part.name].holds  # an arm takes it at the pick and at the goal
    for i, (lo_a, hi_a) in enumerate(boxes):
        for lo_b, hi_b in boxes[i + 1 :]:
            assert np.any(lo_a > hi_b) or np.any(lo_b > hi_a)  # footprints do not overlap


def test_contacts_become_fasten_contact(side_table):
    root, _, design = side_table
    data = yaml.safe_load((root / "task" / "task.yaml").read_text())
    assert data["fasten"] == "contact" and data["contact_tolerance_m"] == 0.001
    assert "overlaps" not in data
    assert sorted(c.parts for c in design.contacts) == [(f"leg_{k}", "top") for k in range(1, 5)]


def test_same_seed_same_task_other_seed_other_layout(side_table, tmp_path):
    root, _, _ = side_table
    make_task(root / "assembled", tmp_path / "again", seed=3)
    make_task(root / "assembled", tmp_path / "other", seed=4)

    assert_same_world(tmp_path / "again", root / "task")  # the name is the folder's
    assert world_differences(read_world(tmp_path / "other"), read_world(root / "task"))


def test_yaml_source_with_a_dowel_through_a_solid_panel_lists_the_overlap(tmp_path):
    """A dowel drawn through an undrilled panel: the overlap is measured and listed, the task loads."""
    source = tmp_path / "assembled"
    source.mkdir()
    trimesh.creation.box((0.20, 0.12, 0.02)).export(source / "panel.stl")
    trimesh.creation.cylinder(0.005, 0.10, sections=16).export(source / "dowel.stl")
    trimesh.creation.box((0.02, 0.12, 0.10)).export(source / "side.stl")
    parts = [
        {"name": "panel", "mesh": "panel.stl", "pose": [0, 0, 0.01, 0, 0, 0]},
        {"name": "side", "mesh": "side.stl", "pose": [0.0, 0, 0.07, 0, 0, 0]},
        {"name": "dowel", "mesh": "dowel.stl", "pose": [0.07, 0, 0.05, 0, 0, 0]},
    ]
    (source / "model.yaml").write_text(yaml.safe_dump({"parts": parts}))
    task, design = make_task(source / "model.yaml", tmp_path / "task", base="panel", seed=0)
    data = yaml.safe_load((tmp_path / "task" / "task.yaml").read_text())
    (a, b, depth), *_ = data["overlaps"]
    assert {a, b} == {"dowel", "panel"} and 0.001 < depth <= 0.05  # the loader accepts it (loaded)
    assert design.upside_down is False
    assert {p.name for p in task.parts} == {"panel", "side", "dowel"}


def test_pair_contacts_tell_gap_touch_and_overlap_apart():
    a = trimesh.creation.box((0.1, 0.1, 0.02))
    touch = trimesh.creation.box((0.02, 0.02, 0.1)).apply_translation((0, 0, -0.06))
    deep = trimesh.creation.box((0.02, 0.02, 0.1)).apply_translation((0.03, 0, -0.058))
    gap = trimesh.creation.box((0.02, 0.02, 0.1)).apply_translation((-0.03, 0, -0.0605))
    far = trimesh.creation.box((0.02, 0.02, 0.1)).apply_translation((0, 0.03, -0.065))
    found = {c.parts: c for c in pair_contacts({"a": a, "t": touch, "d": deep, "g": gap, "f": far}, 1e-3)}
    assert set(found) == {("a", "t"), ("a", "d"), ("a", "g")}
    assert found[("a", "t")].depth_m < 1e-9 and found[("a", "g")].gap_m == pytest.approx(5e-4, abs=1e-6)
    assert found[("a", "d")].depth_m == pytest.approx(0.002, abs=1e-6)


def _too_big(folder):
    """A 0.64 x 1.2 m board with a post at each corner: whichever way it lies on the 0.7 x 1.3 m
    table, the far corners are 1 m from the robot, out of both arms' reach."""
    folder.mkdir()
    trimesh.creation.box((0.64, 1.2, 0.02)).apply_translation((0, 0, 0.01)).export(folder / "board.stl")
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        post = trimesh.creation.box((0.03, 0.03, 0.3)).apply_translation((sx * 0.3, sy * 0.58, 0.17))
        post.export(folder / f"post_{k + 1}.stl")
    return folder


def test_a_model_too_big_for_the_reach_names_the_part(tmp_path, capsys):
    source = _too_big(tmp_path / "big")
    with pytest.raises(PlacementError, match=r"^part post_\d: goal out of reach of both arms"):
        make_task(source, tmp_path / "task")
    assert make_task_cli(["--assembled", str(source), "--out", str(tmp_path / "cli")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: make_task: part post_") and "out of reach" in err and "\n" not in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--base", "shelf"], "--base: no part 'shelf'"),
        (["--scene", "worlds/nowhere"], "task folder not found"),
    ],
)
def test_bad_arguments_are_one_line_errors(side_table, tmp_path, capsys, args, message):
    root, _, _ = side_table
    assert make_task_cli(["--assembled", str(root / "assembled"), "--out", str(tmp_path / "t"), *args]) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_missing_source_is_a_one_line_error(tmp_path):
    with pytest.raises(AssemblyError, match="assembled model not found"):
        make_task(tmp_path / "nothing", tmp_path / "task")


def test_written_task_reloads(side_table):
    root, task, _ = side_table
    again = load_task(root / "task")
    assert [p.name for p in again.parts] == [p.name for p in task.parts]


def test_carry_poses_lift_cross_and_set_down():
    pick = np.eye(4)
    pick[:3, 3] = [0.4, 0.3, 0.62]
    goal = np.eye(4)
    goal[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    goal[:3, 3] = [0.6, 0.0, 0.7]
    poses = carry_poses(pick, goal)
    np.testing.assert_allclose(poses[0], pick)
    np.testing.assert_allclose(poses[-1], goal)
    assert poses[1, 2, 3] == pytest.approx(0.7 + LIFT_M) and poses[-2, 2, 3] == pytest.approx(0.7 + LIFT_M)
    np.testing.assert_allclose(poses[1][:2, 3], pick[:2, 3])  # straight up, then across
    np.testing.assert_allclose(poses[-2][:2, 3], goal[:2, 3])  # across, then straight down


def test_a_panel_standing_in_front_blocks_the_carry_and_the_layout_keeps_clear(tmp_path):
    """A desk: its side carried across the table sweeps the arm over a panel standing in its way
    (the kit's old layout); make_task now leaves every carry's sweep clear of the other parts."""
    task = load_task(WORLDS / "kit_desk")
    reach = ReachModel(torso_pose(task))
    side = task.part("side_left")
    grasp = side.grasps[0]
    arm = "left" if grasp.arm == "any" else grasp.arm
    old_pick = pose_from_xyzrpy([0.385, 0.425, 0.72, np.pi, 0.0, np.pi / 2])  # where it lay before
    panel = task.part("modesty_panel")
    standing = pose_from_xyzrpy([0.385, 0.145, 0.78, -np.pi / 2, 0.0, 0.0])  # in front of the desk
    sweep = arm_sweep(reach, arm, grasp, old_pick, side.goal)
    assert sweep and Obstruction.of([(panel.mesh, standing)]).hits(sweep)
    moving = [p for p in task.parts if not np.allclose(p.initial, p.goal)]
    for part in moving:
        first = part.grasps[0]
        others = Obstruction.of([(p.mesh, p.initial) for p in moving if p is not part])
        sweeps = [arm_sweep(reach, arm, first, part.initial, part.goal) for arm in _arms(first)]
        assert any(s is not None and not others.hits(s) for s in sweeps), part.name


def _arms(grasp) -> tuple[str, ...]:
    return ("left", "right") if grasp.arm == "any" else (grasp.arm,)


def _turn(part) -> float:
    return rotation_angle(part.initial[:3, :3], part.goal[:3, :3])


def _down(part, pose) -> float:
    return -float((pose[:3, :3] @ part.grasps[0].tool_in_part[:3, 0])[2])


def test_panels_lie_as_they_stand_at_their_goals_taken_from_above():
    """The drawer box's panels stand at their goals and can stand so on the table: they are laid
    that way (the carry turns them by less than 45 degrees) and taken from above at both ends,
    not on their dowel ends with a slanted grasp because that fitted a row nearer the robot."""
    task = load_task(WORLDS / "kit_drawer_box")
    moving = [p for p in task.parts if not np.allclose(p.initial, p.goal)]
    assert {p.name for p in moving} == {"back", "front", "side_left", "side_right"}
    for part in moving:
        assert _turn(part) < np.pi / 4, part.name
        assert min(_down(part, part.initial), _down(part, part.goal)) > 0.99, part.name


def test_shelves_stand_on_a_long_edge_for_a_quarter_turn():
    """A shelf lying flat has no grasp off the table; on its long edge, taken from above on the
    front edge, the carry turns it by 90 degrees (not 120, as on its short edge)."""
    task = load_task(WORLDS / "kit_bookcase")
    for name in ("shelf_1", "shelf_2", "top"):
        assert _turn(task.part(name)) == pytest.approx(np.pi / 2, abs=1e-6), name


@pytest.mark.parametrize("world", ["kit_bookcase", "kit_drawer_box"])
def test_no_part_is_laid_where_another_parts_gripper_goes(world):
    """Each part's first grasp, open at the pick and at the pre-grasp, misses every other part
    lying out: a part laid later keeps out of the grippers of those laid before it."""
    task = load_task(WORLDS / world)
    reach = ReachModel(torso_pose(task))
    moving = [p for p in task.parts if not np.allclose(p.initial, p.goal)]
    for part in moving:
        others = Obstruction.of([(p.mesh, p.initial) for p in moving if p is not part])
        assert not others.hits(reach.gripper_at(part.initial, part.grasps[0])), part.name


def test_a_scene_the_base_drives_in_keeps_its_surfaces(side_table, tmp_path):
    """Laid out in wide_table, the task keeps the scene's surfaces (where base stations face);
    laid out in the fixed-base table scene, it has none."""
    root, fixed, _ = side_table
    task, _ = make_task(root / "assembled", tmp_path / "task", scene=WORLDS / "wide_table", seed=3)
    scene = load_task(WORLDS / "wide_table")
    assert task.surfaces == scene.surfaces and fixed.surfaces == ()
