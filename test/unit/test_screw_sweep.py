"""The screw rule of the removal sweeps on real meshes: FurnitureBench's square table at life size
(scale 4), where a threaded leg pulled straight out of its hole meets the flanks. Along the
thread's axis the leg turns out (the thread's contacts left out, as the simulator leaves them
out); sideways and into the top it stays blocked; without the screw the same pair is judged by
the straight sweep, as before."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from pr2_assembly.authoring.assembled_model import assembled_model
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.order_check import NoOrderError, check_order
from pr2_assembly.authoring.task_making import Design
from pr2_assembly.authoring.task_writer import write_task
from pr2_assembly.model import load_task
from pr2_assembly.model.connections import ThreadAxis, ThreadPair, in_thread
from pr2_assembly.object_planning.object_planner import plan as plan_paths
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.order_diagnosis import first_deepening
from pr2_assembly.task_planning.task_planner import plan as plan_task
from pr2_assembly.task_planning.thread_sweep import ThreadSweep

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
LEG, TOP = "square_table_leg4", "square_table_top"
UP, DOWN = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
SIDEWAYS = [np.array(v, float) for v in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0))]


@pytest.fixture(scope="module")
def life_size(tmp_path_factory):
    """The top and one leg at scale 4 on worlds/island_table: the task with its screw, and the
    same task without ``connections``."""
    sources = [s for s in furniture_bench_source("square_table", 4.0) if s.name in (LEG, TOP)]
    assembled = assembled_model(sources, load_task("worlds/island_table"), TOP, "no", 1e-3)
    task = assembled.goal_task(tmp_path_factory.mktemp("table") / "task")
    plain = replace(task, contacts=replace(task.contacts, connections=()))
    return AssemblyModel(task).build(), AssemblyModel(plain).build(), assembled


def test_the_life_size_thread_is_found_at_four_times_its_pitch(life_size):
    screwed, _, _ = life_size
    (screw,) = screwed.task.contacts.threads()
    assert 0.036 < abs(screw.thread.pitch_m) < 0.039  # 4 x the 9.4 mm of the kit's real size
    assert 0.08 < screw.thread.length_m < 0.11  # 4 x its 2.3 to 2.6 cm of flanks
    _, axis = screw.thread.in_world(screwed.task.part(screw.parts[0]).goal)
    assert abs(axis @ UP) > 0.999


def test_a_screwed_leg_turns_out_along_its_axis_and_no_other_way(life_size):
    screwed, _, _ = life_size
    leg = screwed.task.part(LEG)
    assert TOP not in screwed.removal_blockers(leg, UP)  # out of the thread: a screw motion
    assert TOP in screwed.removal_blockers(leg, DOWN)  # the shoulder, outside the thread, blocks
    for side in SIDEWAYS:  # measured, not only declared by the thread
        assert TOP in screwed.removal_blockers(leg, side, skip_decided=False)
    assert np.isnan(first_deepening(screwed, LEG, TOP, UP)[0])  # the diagnosis agrees


def test_without_the_screw_the_straight_sweep_meets_the_flanks(life_size):
    _, plain, _ = life_size
    leg = plain.task.part(LEG)
    assert TOP in plain.removal_blockers(leg, UP)
    travel, start, depth = first_deepening(plain, LEG, TOP, UP)
    assert travel > 0 and depth > start + 1e-3


def test_one_cylinder_rule_for_sweeps_and_simulator():
    thread = ThreadAxis((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.0375, 0.049, 0.1)
    points = [(0.05, 0.0, 0.0), (0.052, 0.0, 0.0), (0.0, 0.0, 0.051), (0.0, 0.0, 0.053)]
    assert in_thread(points, np.zeros(3), UP, thread).tolist() == [True, False, True, False]
    pair = ThreadPair("leg", "top", thread, np.eye(4))
    along = ThreadSweep(pair, np.eye(4), np.eye(4), True, UP)
    assert along.inside([(0.0, 0.0, 0.14)], 0.1)[0]  # the cylinder moves with its part
    assert not ThreadSweep(pair, np.eye(4), np.eye(4), False, UP).inside([(0.0, 0.0, 0.14)], 0.1)[0]
    slanted = ThreadSweep(pair, np.eye(4), np.eye(4), True, np.array([0.05, 0.0, 1.0]) / np.hypot(0.05, 1.0))
    assert slanted.cylinder(0.05) is not None and slanted.cylinder(0.1) is None  # 3 mm off: not coaxial


def test_make_tasks_order_check_follows_the_screw_rule(life_size):
    screwed, plain, _ = life_size
    check_order(screwed.task)  # orders: the leg turns out of its thread
    with pytest.raises(NoOrderError, match=r"along \+z \(its freest direction\) the contact") as error:
        check_order(plain.task)
    assert LEG in str(error.value) and TOP in str(error.value)


def _written(assembled, folder, threaded: bool):
    """The pair as make_task's writer writes it, the leg lying 12 cm beside its goal, 20 cm up."""
    m = assembled
    goals = assembled_goals(m.sources, m.turn, m.surface, (m.surface.lower + m.surface.upper) / 2)
    start = goals[LEG].copy()
    start[:3, 3] += (-0.12, 0.0, 0.2)
    placed = {LEG: SimpleNamespace(pose=start, holds=[])}
    contacts = m.contacts if threaded else [replace(c, thread=None) for c in m.contacts]
    parts = m.scene, m.surface, m.parts, TOP, False, contacts
    design = Design("table", *parts, 1e-3, m.kept, goals, placed, {})
    folder.mkdir()
    return load_task(write_task(design, folder))


def test_the_object_planner_inserts_the_life_size_leg_along_its_thread(life_size, tmp_path):
    _, _, assembled = life_size
    task = _written(assembled, tmp_path / "screwed", True)
    steps = plan_task(task, time_budget_s=30.0).steps
    paths = plan_paths(task, steps, time_budget_s=30.0, seed=0, carry=False)
    assert paths.success, paths.message
    (path,) = paths.paths
    inserting = path.poses[[k for k, phase in enumerate(path.phases) if phase == "insert"]]
    travel = inserting[:, :3, 3] - task.part(LEG).goal[:3, 3]
    assert np.max(travel[:, 2]) > 0.02 and np.allclose(travel[:, :2], 0.0, atol=1e-3)  # down the axis
    plain = _written(assembled, tmp_path / "plain", False)  # the same insert, judged straight
    paths = plan_paths(plain, steps, time_budget_s=30.0, seed=0, carry=False)
    assert not paths.success and TOP in paths.message
