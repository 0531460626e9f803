"""make_task's holds: grasps that hold all along the carry, two-arm pairs, materials, support."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from conftest import WORLDS

from pr2_assembly.arm_planning import one_arm_can_hold, pair_can_hold
from pr2_assembly.authoring import PlacementError, make_task, make_task_summary, task_making
from pr2_assembly.authoring.assembled_source import read_source
from pr2_assembly.authoring.grasp_holds import Hold, carry_rotations, single_grasps
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.rest_poses import footprint, rotation, stable_rotations, support_points
from pr2_assembly.authoring.task_layout import Surface, on_surface
from pr2_assembly.model import Part, load_task
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.solids import solid_volume
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.scenes import KIT, KIT_BASE, KIT_DENSITY
from pr2_assembly.scenes.furniture_kit import write_assembled
from pr2_assembly.scenes.kit_shapes import chamfered_board

TABLE = Surface("table", 0.6, np.array([0.35, -0.65]), np.array([1.05, 0.65]))


def _ends(part):
    return np.stack([part.initial[:3, :3], part.goal[:3, :3]])


def test_the_oak_top_no_gripper_holds_alone_is_laid_out_for_two_arms():
    """kit_nightstand's top (oak, 1.5 kg, held by an edge it slips): make_task writes (right,
    left) pairs that hold it at the pick and at the goal, both arms reach both, and no single."""
    task = load_task(WORLDS / "kit_nightstand")
    top = task.part("top")
    assert top.mass == pytest.approx(750.0 * solid_volume(top.mesh))
    assert top.grasp_pairs
    by_name = {g.name: g for g in top.grasps}
    assert not any(one_arm_can_hold(top, g, _ends(top)) for g in top.grasps)
    reach = ReachModel(torso_pose(task))
    for right, left in top.grasp_pairs:
        pair = {"right": by_name[right], "left": by_name[left]}
        assert pair_can_hold(top, pair, _ends(top))
        for pose in (top.initial, top.goal):
            assert reach.holds(Hold(tuple(pair.items())), pose, Obstruction())
            y = {side: (reach.torso_inv @ pose @ g.tool_in_part)[1, 3] for side, g in pair.items()}
            assert y["right"] < y["left"]  # the arms do not cross
    for part in task.parts:  # the legs and the shelf stay one-arm parts
        assert part.name == "top" or not part.grasp_pairs


@pytest.mark.parametrize("world", sorted(f"kit_{model}" for model in KIT))
def test_every_single_grasp_written_holds_at_the_pick_and_at_the_goal(world):
    task = load_task(WORLDS / world)
    for part in task.parts:
        if part.grasps and not part.grasp_pairs:
            assert all(one_arm_can_hold(part, g, _ends(part)) for g in part.grasps), part.name


def test_a_grasp_that_holds_a_standing_board_but_not_the_board_lying_flat_is_dropped():
    """A 60 x 20 cm shelf standing on its long edge, carried to lie flat: grasps on its top
    edge away from the middle hold it standing and slip once it is flat."""
    mesh = trimesh.creation.box((0.20, 0.596, 0.018))
    part = Part("top", mesh, "top.stl", np.eye(4), np.eye(4), 600.0 * solid_volume(mesh))
    pick = on_surface(mesh, _standing_on_long_edge(), TABLE, (0.45, 0.0))
    goal = np.eye(4)
    goal[:3, 3] = (0.6, 0.0, 0.8)
    at_pick = set(single_grasps(part, pick))
    carried = set(single_grasps(part, pick, goal))
    assert carried < at_pick  # some grasps that hold at the pick are dropped
    rotations = carry_rotations(pick, goal)
    assert all(one_arm_can_hold(part, g, rotations) for g in carried)
    assert not any(one_arm_can_hold(part, g, rotations) for g in at_pick - carried)


def _standing_on_long_edge() -> np.ndarray:
    turn = np.eye(4)  # part -x points up: the front edge on top, the board's face along y-z
    turn[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    return turn


def test_a_chamfered_board_rests_on_its_box_as_the_checker_sees_it():
    """Small chamfers leave the board a box for the task checker and the simulator: its corners
    count as support, so no rest stands on a chamfer face and the lowest point is the corner's."""
    mesh = chamfered_board((0.32, 0.32, 0.02), 0.006)
    points = support_points(mesh)
    assert np.ptp(points, axis=0) == pytest.approx([0.32, 0.32, 0.02], abs=1e-6)
    turned = rotation("z", np.pi / 4)
    lowest = footprint(mesh, rotation("x", np.pi / 2) @ turned)[2]
    assert lowest == pytest.approx(-0.16 * np.sqrt(2), abs=1e-6)  # a corner, not the chamfer
    part = Part("top", mesh, "top.stl", np.eye(4), np.eye(4), 1.0)
    for rest, _ in stable_rotations(part):
        height = np.ptp(points @ rest[:3, :3].T, axis=0)[2]
        assert min(abs(height - e) for e in (0.32, 0.02)) < 1e-6


def _source(tmp_path, density):
    folder = tmp_path / "model"
    folder.mkdir()
    for name, mesh in KIT["nightstand"]().items():
        mesh.export(folder / f"{name}.stl")
    parts = [{"name": n, "mesh": f"{n}.stl", "pose": [0, 0, 0, 0, 0, 0]} for n in KIT["nightstand"]()]
    parts[-1]["density"] = density
    (folder / "model.yaml").write_text(yaml.safe_dump({"parts": parts}))
    return folder / "model.yaml"


def test_a_yaml_source_gives_a_part_its_material(tmp_path):
    sources = {s.name: s for s in read_source(_source(tmp_path, 750.0))}
    assert sources["top"].density == 750.0 and sources["leg_1"].density is None


@pytest.mark.parametrize("density", [-1.0, "oak", float("nan")])
def test_a_bad_density_is_a_one_line_error_naming_the_field(tmp_path, density):
    with pytest.raises(TaskFileError, match=r"model\.yaml: parts\[top\]\.density: expected") as error:
        read_source(_source(tmp_path, density))
    assert "\n" not in str(error.value)


def test_the_summary_says_which_part_two_arms_carry(tmp_path):
    source = write_assembled(KIT["nightstand"](), tmp_path / "assembled", KIT_DENSITY["nightstand"])
    _, design = make_task(source, tmp_path / "task", base=KIT_BASE["nightstand"])
    lines = {line.split()[0]: line for line in make_task_summary(design).splitlines()[1:-1]}
    assert "arms left+right" in lines["top"] and "two-arm pairs" in lines["top"]
    assert "two-arm" not in lines["leg_1"]


def _wall_shelf() -> dict:
    """A 60 x 20 cm wall shelf: bottom, two sides standing on it at its ends, a top across them."""
    depth, thick, height, inner = 0.20, 0.018, 0.22, 0.56
    parts = {"bottom": trimesh.creation.box((depth, inner, thick)).apply_translation((0, 0, thick / 2))}
    for name, sy in (("side_left", 1), ("side_right", -1)):
        side = chamfered_board((depth, thick, height), 0.003)
        parts[name] = side.apply_translation((0, sy * (inner / 2 + thick / 2), height / 2))
    top = chamfered_board((depth, inner + 2 * thick, thick), 0.006)
    parts["top"] = top.apply_translation((0, 0, height + thick / 2))
    return parts


def _spy_layouts(monkeypatch, fail=False) -> list:
    """(outcome, base goal position) of every lay_out make_task calls (``fail``: all raise)."""
    calls, real = [], task_making.lay_out

    def spy(parts, base, goals, *rest):
        where = goals[base][:3, 3].copy()
        try:
            if fail:
                raise PlacementError(f"part top: no room (layout {len(calls) + 1})")
            placed = real(parts, base, goals, *rest)
        except PlacementError:
            calls.append(("failed", where))
            raise
        calls.append(("laid", where))
        return placed

    monkeypatch.setattr(task_making, "lay_out", spy)
    return calls


def test_when_no_layout_fits_one_assembly_placement_the_next_is_tried(tmp_path, monkeypatch):
    """The wall shelf's first placement in reach leaves its top only a slanted grasp at the goal
    that no resting pose shares; the next placement is laid out, and that is the task."""
    calls = _spy_layouts(monkeypatch)
    source = write_assembled(_wall_shelf(), tmp_path / "assembled")
    _, design = make_task(source, tmp_path / "task", base="bottom")
    outcomes = [outcome for outcome, _ in calls]
    assert outcomes[0] == "failed" and outcomes[-1] == "laid" and "laid" not in outcomes[:-1]
    np.testing.assert_allclose(design.goals["bottom"][:3, 3], calls[-1][1])
    assert not np.allclose(calls[0][1], calls[-1][1])


def test_when_no_placement_can_be_laid_out_the_first_error_is_reported(tmp_path, monkeypatch):
    calls = _spy_layouts(monkeypatch, fail=True)
    source = write_assembled(_wall_shelf(), tmp_path / "assembled")
    with pytest.raises(PlacementError, match=r"^part top: no room \(layout 1\)$"):
        make_task(source, tmp_path / "task", base="bottom")
    assert len(calls) == task_making.MAX_LAYOUT_TRIES
