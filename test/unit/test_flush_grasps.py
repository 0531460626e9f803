"""The chair's nuts (issue 27, scale 1), two general rules on the real FurnitureBench chair.

Grasps whose fingertips end at the part's far face (arm_planning/flush_grasps.py): the nut
screwed against the back has no usual hold at its goal; a flush grasp takes it along its bolt
from outside, the fingertips clear of the back. A part threaded on two axis lines never turns
(model/fastening.py: unturnable_partners): the seat goes on before the nuts on its two bolts.
A screwed part goes in along its thread, not from a hover (object_planning/object_lines.py).
Vertices tell a deep crossing (task_planning/inside_depth.py): the seat cannot lift its bolts
out of the back's closed holes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.arm_planning import propose_grasps
from pr2_assembly.arm_planning.flush_grasps import FLUSH_MARGIN_M, MIN_PAD_CONTACT_M, fingertip_reach
from pr2_assembly.authoring.assembled_model import _as_part, assembled_model, choose_upside_down, work_surface
from pr2_assembly.authoring.assembly_placement import assembled_goals, goal_obstruction
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_holds import single_holds
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.order_check import order_task
from pr2_assembly.authoring.task_layout import rotation
from pr2_assembly.authoring.thread_fit import screw_connections
from pr2_assembly.model import load_task
from pr2_assembly.model.fastening import unturnable_partners
from pr2_assembly.object_planning.object_lines import StepError, hover_pose, straight_out, threaded
from pr2_assembly.object_planning.object_planner import _paddings
from pr2_assembly.object_planning.part_probe import Scene, StepProbes
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.inside_depth import InsideDepth

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
NUT, SEAT, BACK = "chair_nut1", "chair_seat", "chair_back"


def _far_end(mesh, grasp) -> float:
    """How far (m) along the approach the part reaches beyond the grasp's tool point."""
    return float(np.max((mesh.vertices - grasp.tool_in_part[:3, 3]) @ grasp.tool_in_part[:3, 0]))


def test_a_short_block_is_taken_with_the_fingertips_ending_at_its_far_face():
    block = trimesh.creation.box((0.03, 0.03, 0.03))
    flush = propose_grasps(block, samples=60, max_grasps=40, flush=True)
    assert flush and all(g.name.startswith("flush_") for g in flush)
    for grasp in flush:
        _low, padded = fingertip_reach(grasp.width, True)  # closed on it: the furthest forward
        low, front = fingertip_reach(grasp.width, False)
        far = _far_end(block, grasp)  # a corner's, for a slanted approach
        assert padded + FLUSH_MARGIN_M <= far + 1e-6
        if np.max(np.abs(grasp.tool_in_part[:3, 0])) > 0.999:  # square to a face: flush, 1 mm short
            assert padded + FLUSH_MARGIN_M == pytest.approx(far, abs=1e-6)
            assert min(front, far) - max(low, far - 0.03) >= MIN_PAD_CONTACT_M  # the real pads press 1 cm
    usual = propose_grasps(block, samples=60, max_grasps=40)
    assert all(_far_end(block, g) < fingertip_reach(g.width, True)[1] for g in usual)  # they stick out


def test_a_part_longer_than_the_fingertips_reach_has_no_flush_grasp_square_to_a_face():
    flush = propose_grasps(trimesh.creation.box((0.06, 0.06, 0.06)), samples=60, max_grasps=40, flush=True)
    assert all(np.max(np.abs(g.tool_in_part[:3, 0])) < 0.99 for g in flush)  # only across an edge


@pytest.fixture(scope="module")
def chair_at_yaw_0():
    """The real chair as make_task places it first (yaw 0, 0.6 m ahead) on worlds/table."""
    scene = load_task(WORLDS / "table")
    sources = furniture_bench_source("chair")
    surface, kept = work_surface(scene)
    turn = rotation("x", np.pi) if choose_upside_down(sources, SEAT, "auto", 1e-3) else np.eye(4)
    goals = assembled_goals(sources, turn, surface, (0.6, 0.0))
    parts = {s.name: _as_part(s) for s in sources}
    return parts, goals, kept, ReachModel(torso_pose(scene), float(scene.robot.torso_height))


@needs_files
def test_the_chair_nut_has_no_usual_hold_at_its_goal_and_a_flush_one_along_its_bolt(chair_at_yaw_0):
    parts, goals, kept, reach = chair_at_yaw_0
    nut, goal = parts[NUT], goals[NUT]
    at_goal = goal_obstruction(kept, parts, goals, NUT, 1e-3, named=True)
    usual = [reach.verdict(h, goal, at_goal) for h in single_holds(nut, goal)]
    assert len(usual) == 20 and not any(v.works for v in usual)
    assert any(f"hits {SEAT}" in str(v) or f"hits {BACK}" in str(v) for v in usual)
    flush = [
        h for h in single_holds(nut, goal, None, None, flush=True) if reach.verdict(h, goal, at_goal).works
    ]
    assert flush
    bolt = goals[BACK][:3, 3] - goal[:3, 3]  # the nut sits on the back's outer side
    for hold in flush:
        ((_side, grasp),) = hold.grasps
        tool = goal @ grasp.tool_in_part
        assert abs(tool[1, 0]) > 0.99 and tool[:3, 0] @ bolt > 0  # along the bolt, towards the back
        _low, padded = fingertip_reach(grasp.width, True)
        face = np.max((nut.mesh.vertices - grasp.tool_in_part[:3, 3]) @ grasp.tool_in_part[:3, 0])
        assert padded < face  # the padded fingertips end on the nut, short of the back


def _chair_task(tmp_path, names):
    """The real chair's ``names`` at their goals on worlds/table (order_task: as make_task's check)."""
    sources = [s for s in furniture_bench_source("chair") if s.name in names]
    m = assembled_model(sources, load_task(WORLDS / "table"), BACK, "auto", 1e-3)
    goals = assembled_goals(m.sources, m.turn, m.surface, (m.surface.lower + m.surface.upper) / 2)
    screws = screw_connections(m.contacts)
    return order_task(m.scene, m.parts, goals, {}, m.kept, tmp_path, m.tolerance, m.overlaps, screws)


@needs_files
def test_a_seat_threaded_on_two_bolts_never_turns_so_its_nuts_go_on_after_it(tmp_path):
    task = _chair_task(tmp_path, (BACK, SEAT, NUT, "chair_nut2"))
    assert unturnable_partners(task)[SEAT] == {NUT, "chair_nut2"}  # two parallel bolts 7 cm apart
    assert not unturnable_partners(task)[NUT]  # a nut has one thread: it turns onto its bolt
    model = AssemblyModel(task).build()
    for direction, blockers in zip(model.directions[SEAT], model.block_parts[SEAT]):
        assert {NUT, "chair_nut2"} <= blockers, direction  # along its bolts too
    # the seat comes out after both nuts (the search itself stops earlier: the back and the
    # seat on their own topple, test_standing.py)
    assert model.free_direction(SEAT, {BACK, NUT}) is None
    assert model.free_direction(SEAT, {BACK}) is not None


@needs_files
def test_a_nut_goes_onto_its_bolt_along_the_axis_not_from_a_hover_above_it(tmp_path):
    task = _chair_task(tmp_path, (BACK, SEAT, NUT))
    scene = Scene.of(task)
    goals = {p.name: p.goal for p in task.parts}
    world = {BACK: goals[BACK], SEAT: goals[SEAT]}  # the seat's bolt through the back, nut off
    probes = StepProbes.build(scene, world, NUT, _paddings(task, scene.lengths.clearance, scene.lengths))
    approach = np.array([0.0, 1.0, 0.0])  # the bolt's axis (world y), towards the back
    assert threaded(probes)
    assert hover_pose(probes, goals[NUT], approach) is goals[NUT]  # sideways, yet no hover
    out = straight_out(probes, goals[NUT], -approach, scene.lengths.min_insert, "backing out")
    assert out >= scene.lengths.min_insert
    raised = goals[NUT].copy()
    raised[2, 3] += scene.lengths.hover[0]  # 5 mm up: off the thread's axis, whose rule then lapses
    with pytest.raises(StepError, match=f"blocked by {SEAT}"):
        straight_out(probes, raised, -approach, scene.lengths.min_insert, "backing out")


@needs_files
def test_the_seat_cannot_lift_its_bolts_out_of_the_backs_holes_it_slides_out_along_them(tmp_path):
    task = _chair_task(tmp_path, (BACK, SEAT))
    seat, back = task.part(SEAT), task.part(BACK)
    inside = InsideDepth(back.mesh, back.goal)
    vertices = seat.mesh.vertices @ seat.goal[:3, :3].T + seat.goal[:3, 3]
    assert inside.depth(vertices) < 1e-3  # at the goal the bolts touch the holes' walls
    up, out = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])  # out: along the bolts
    assert inside.depth(vertices + 0.005 * up) > 0.003  # the bolts 3.9 mm into the back's posts
    assert inside.depth(vertices + 0.01 * out) < 1e-3
    model = AssemblyModel(task).build()
    blocked = {tuple(np.round(d, 3)): b for d, b in zip(model.directions[SEAT], model.block_parts[SEAT])}
    assert BACK in blocked[(0.0, 0.0, 1.0)]  # the triangles' depth alone let it lift
    assert BACK not in blocked[(0.0, 1.0, 0.0)]
