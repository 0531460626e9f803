"""Free-flying tasks (MSL folders, ``robot: none``): task plan, scaled lengths, paths, budget, replay."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.bench import bench_msl, msl_reference
from pr2_assembly.cli import assemble
from pr2_assembly.model import Obstacle, load_task, msl_format, work_clock
from pr2_assembly.model.errors import ErrorCode, RequestError
from pr2_assembly.model.geometry import pose_error
from pr2_assembly.object_planning import object_planner, part_probe, piece_probe, scale
from pr2_assembly.pipeline.replay import read_paths, replay_frames
from pr2_assembly.scenes import msl_problems
from pr2_assembly.task_planning import task_planner


@pytest.fixture(scope="module")
def msl_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("msl")
    return {name: msl_problems.write(name, root) for name in msl_problems.PROBLEMS}


def _scaled(task, factor: float, step: float | None):
    """``task`` with every length times ``factor``, free-flying, check step ``step``."""
    parts = []
    for part in task.parts:
        initial, goal = part.initial.copy(), part.goal.copy()
        initial[:3, 3] *= factor
        goal[:3, 3] *= factor
        parts.append(replace(part, mesh=part.mesh.copy().apply_scale(factor), initial=initial, goal=goal))
    obstacles = []
    for obstacle in task.obstacles:
        pose = obstacle.pose.copy()
        pose[:3, 3] *= factor
        obstacles.append(Obstacle(obstacle.name, obstacle.mesh.copy().apply_scale(factor), "", pose))
    workspace = tuple(np.asarray(b) * factor for b in task.workspace)
    return replace(
        task, parts=tuple(parts), obstacles=tuple(obstacles), workspace=workspace, robot=None, step_m=step
    )


def test_every_generated_problem_loads_as_msl_ships_it(msl_root):
    for name, folder in msl_root.items():
        assert (folder / "Robot").is_file() and (folder / "InitialState").is_file()
        task = load_task(folder)
        assert task.free_flying and task.step_m == msl_problems.STEP and len(task.parts) == 1
        plan = task_planner.plan(task)
        assert plan.success and [s.part for s in plan.steps] == ["part0"], name


def test_a_pr2_world_keeps_todays_lengths():
    task = load_task(WORLDS / "bookshelf")
    lengths = scale.lengths_for(task)
    assert lengths == scale.PR2
    assert (lengths.check_step, lengths.clearance, lengths.recheck_step) == (0.01, 0.005, 0.0025)
    assert (lengths.waypoint_step, lengths.min_insert, lengths.hover) == (0.01, 0.05, (0.005, 0.002))
    free = replace(task, robot=None)  # PR2-sized without the robot: the same lengths
    assert scale.lengths_for(free) == scale.PR2


def test_an_msl_world_at_100x_gets_100x_steps():
    task = load_task(WORLDS / "three_blocks")
    unit = scale.lengths_for(_scaled(task, 1.0, 0.01))  # PlannerDeltaT 0.01 in a metre world
    big = scale.lengths_for(_scaled(task, 100.0, 1.0))
    for field in (
        "check_step",
        "clearance",
        "recheck_step",
        "line_step",
        "room",
        "waypoint_step",
        "max_line",
    ):
        assert getattr(big, field) == pytest.approx(100 * getattr(unit, field)), field
    # without PlannerDeltaT the size decides (beyond the PR2-sized band): also proportional
    small, large = (scale.lengths_for(_scaled(task, f, None)) for f in (10.0, 1000.0))
    assert large.check_step == pytest.approx(100 * small.check_step)


def test_the_same_problem_at_100x_plans_the_same_path_at_100x(msl_root):
    task = load_task(msl_root["cage"])
    big = _scaled(task, 100.0, 100 * task.step_m)
    small_plan = object_planner.plan(task, task_planner.plan(task).steps, time_budget_s=20.0, seed=3)
    big_plan = object_planner.plan(big, task_planner.plan(big).steps, time_budget_s=20.0, seed=3)
    assert small_plan.success and big_plan.success
    small_path, big_path = small_plan.paths[0], big_plan.paths[0]
    assert len(big_path.poses) == len(small_path.poses) < 1000
    assert np.allclose(big_path.poses[:, :3, 3], 100 * small_path.poses[:, :3, 3], atol=1e-3)


def test_free_flying_paths_avoid_the_obstacles_exactly(msl_root):
    task = load_task(msl_root["slot"])
    plan = object_planner.plan(task, task_planner.plan(task).steps, time_budget_s=20.0, seed=0)
    assert plan.success, plan.message
    assert plan.stats["parts"][0]["carrier"] == ""  # no robot
    path = plan.paths[0]
    assert np.allclose(path.poses[0], task.parts[0].initial) and np.allclose(
        path.poses[-1], task.parts[0].goal
    )
    scene = part_probe.Scene(task)
    probes = part_probe.StepProbes.build(scene, {}, "part0", (0.0, 0.0, 0.0))
    step = scale.lengths_for(task).check_step / 10  # 10x finer than the planner's own step
    for a, b in zip(path.poses[:-1], path.poses[1:]):
        assert piece_probe.segment_free(probes.exact, a, b, probes.radius, step)
    for a, b in zip(path.poses[:-1], path.poses[1:]):  # densified to the task's waypoint step
        assert pose_error(a, b)[0] <= scale.lengths_for(task).waypoint_step + 1e-9


def test_a_2s_budget_bounds_the_whole_call(msl_root):
    """The slot closed: no path exists; the call must give up by its budget."""
    task = load_task(msl_root["slot"])
    wall = msl_problems._wall_with_hole(0.0, 2.0, 30.0, (-7.0, 7.0), (-0.5, 0.5))
    closed = replace(task, obstacles=(Obstacle("Obst", wall, "Obst", np.eye(4)),))
    steps = task_planner.plan(closed).steps
    # The budget is in work seconds (the count, not the load, ends a search): the count is
    # asserted; wall time only guards against a hang, since it grows with the machine's load.
    counted, began = work_clock.units(), time.perf_counter()
    plan = object_planner.plan(closed, steps, time_budget_s=2.0, seed=0)
    spent, elapsed = work_clock.spent_s(counted), time.perf_counter() - began
    assert not plan.success and plan.error_code == ErrorCode.TIMEOUT
    assert 1.5 < spent < 2.5, f"a 2 s budget counted {spent:.2f} work s"
    assert elapsed < 60.0, f"a 2 s budget took {elapsed:.1f} s of wall time"


def test_robot_none_world_plans_paths_in_the_parts_order(world_copy):
    _, data, save = world_copy("three_blocks")
    data["robot"] = "none"
    task = load_task(save())
    plan = task_planner.plan(task)
    assert [s.part for s in plan.steps] == [p.name for p in task.parts if p.needs_move]
    assert all(s.stage == "build" for s in plan.steps)


def test_assemble_takes_an_msl_folder_end_to_end(msl_root, tmp_path, capsys):
    out = tmp_path / "out"
    code = assemble.main(["--task", str(msl_root["cage"]), "--out", str(out), "--object-budget", "20"])
    printed = capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    plan = json.loads((out / "plan.json").read_text())
    assert code == 0 and report["success"], report["message"]
    assert "stopping after object planning" in printed and plan["motions"] == []
    assert [p["part"] for p in plan["paths"]] == ["part0"] and report["steps"][0]["planned"]
    assert plan["paths"][0]["clearance"] > 0.0 and report["error_code"] == 0
    paths = read_paths(out / "plan.json")
    task = load_task(msl_root["cage"])
    frames = list(replay_frames(task, paths, stride=10))
    assert np.allclose(frames[0]["part0"], paths[0][1][0], atol=1e-5)
    assert np.allclose(frames[-1]["part0"], task.parts[0].goal, atol=1e-4)


def test_reference_planner_and_bench_line(msl_root):
    task = load_task(msl_root["cage"])
    solved, seconds = msl_reference.plan(task, task.step_m, time_budget_s=20.0, seed=0)
    assert solved and seconds > 0
    rows = [bench_msl.run_problem(msl_root["cage"], seeds=[0], budget=20.0)]
    line = bench_msl.summary_line(rows)
    assert line.startswith("msl: problems=1 project_success=1/1 reference_success=1/1 median_ratio=")


def test_msl_round_trip_of_a_generated_problem(msl_root, tmp_path):
    task = load_task(msl_root["corner"])
    again = load_task(msl_format.write_folder(task, tmp_path / "again"))
    assert np.allclose(again.parts[0].goal, task.parts[0].goal, atol=1e-6)
    assert again.step_m == task.step_m and np.allclose(again.workspace[1], task.workspace[1])


def test_a_free_flying_task_is_not_simulated(msl_root):
    from pr2_assembly.simulation.simulation import Simulation

    with pytest.raises(RequestError, match="no robot"):
        Simulation(load_task(msl_root["cage"]))


def _exactly_free(task, path) -> bool:
    """Every pose of the path, densified to a quarter step, free of the obstacles' real triangles."""
    scene = part_probe.Scene(task)
    probes = part_probe.StepProbes.build(scene, {}, path.part, (0.0, 0.0, 0.0))
    step = scene.lengths.recheck_step
    return all(
        piece_probe.segment_free(probes.exact, a, b, probes.radius, step)
        for a, b in zip(path.poses[:-1], path.poses[1:])
    )


@pytest.mark.parametrize("name", ["grid", "corner"])
def test_narrow_problems_fall_back_to_the_exact_check(msl_root, name):
    task = load_task(msl_root[name])
    steps = task_planner.plan(task).steps
    plan = object_planner.plan(task, steps, time_budget_s=20.0, seed=0)
    assert plan.success and plan.error_code == ErrorCode.SUCCESS, plan.message
    path = plan.paths[0]
    margin = scale.lengths_for(task).clearance
    assert path.margin == 0.0 and 0.0 < path.clearance < margin  # narrower than the margin
    assert plan.stats["least_clearance"] == path.clearance
    assert _exactly_free(task, path)


def test_a_roomy_problem_keeps_its_margin(msl_root):
    task = load_task(msl_root["cage"])
    plan = object_planner.plan(task, task_planner.plan(task).steps, time_budget_s=20.0, seed=0)
    margin = scale.lengths_for(task).clearance
    assert plan.success and plan.paths[0].margin == margin and plan.paths[0].clearance >= margin


def test_shortcutting_stops_at_its_deadline(msl_root):
    from ompl import base

    from pr2_assembly.object_planning import se3_planning

    task = load_task(msl_root["cage"])
    space = se3_planning.make_space(*task.workspace)
    si = base.SpaceInformation(space)
    si.setStateValidityChecker(lambda state: True)
    si.setup()
    assert se3_planning.shortcut_path(si, None, deadline=work_clock.units() - 1) == 0


def test_a_run_time_limit_caps_the_next_attempt_and_shrinks_no_budget():
    """The limit is wall time: it only caps (a shrunk budget would plan differently when slow)."""
    from pr2_assembly.pipeline import stages

    settings = stages.Settings(object_time_budget_s=8.0, time_limit_s=10.0)
    began = time.perf_counter() - 7.0
    assert stages._within_limit(settings, began) is settings
    assert 2.0 < stages._wall_left(settings, began) <= 3.0
    assert stages._within_limit(settings, time.perf_counter() - 11.0) is None
    unlimited = replace(settings, time_limit_s=None)
    assert stages._within_limit(unlimited, began) is unlimited


def test_a_blocked_line_speaks_in_the_task_units(msl_root):
    task = load_task(msl_root["corner"])
    scene = part_probe.Scene(task)
    probes = part_probe.StepProbes.build(scene, {}, "part0", (scene.lengths.clearance, 0.0, 1.0))
    up = np.array([0.0, 0.0, 1.0])
    length, reason = probes.line_out(task.parts[0].initial, up, 1.0, 0.05, 1.0, 10.0)
    assert length is None and reason.endswith("blocked by Obst at 2.200")  # no unit, no "m"


def test_the_triangle_search_check_and_its_containment_re_check(msl_root):
    from pr2_assembly.object_planning import object_lines
    from pr2_assembly.object_planning.triangle_probe import TriangleProbe

    task = load_task(msl_root["corner"])
    scene = part_probe.Scene(task)
    probes = part_probe.StepProbes.build(scene, {}, "part0", (scene.lengths.clearance, 0.0, 1.0))
    assert isinstance(probes.margin, TriangleProbe)
    start = task.parts[0].initial
    rng = np.random.default_rng(0)
    for _ in range(200):  # outside the obstacles both checks agree
        pose = start.copy()
        pose[:3, 3] += rng.uniform(-1.0, 1.0, 3) * [1.0, 3.0, 1.0]
        grown = piece_probe.PartProbe(scene.grown["part0"], scene.lengths.clearance, probes.exact.manager)
        assert probes.margin.free(pose) == grown.free(pose)
    inside = np.eye(4)
    inside[:3, 3] = (18.0, -18.0, 0.0)  # deep in the inner block: no triangle crosses
    assert probes.margin.free(inside) and not probes.exact.free(inside)
    task = load_task(msl_root["slot"])  # a box body: the margin covers, the solids re-check
    scene = part_probe.Scene(task)
    probes = part_probe.StepProbes.build(scene, {}, "part0", (scene.lengths.clearance, 0.0, 1.0))
    assert probes.margin_covers()
    in_wall = np.eye(4)
    in_wall[:3, 3] = (0.0, 0.0, 15.0)  # in the wall above the hole: the re-check must look
    assert not probes.exact.free(in_wall)
    poses = [task.parts[0].initial, in_wall, task.parts[0].goal]
    assert not object_lines.path_free(probes, poses, ["transfer"] * 3, planned=True)
    assert object_lines.path_free(probes, poses[::2], ["transfer"] * 2, planned=True)  # not looked at


def test_collision_pairs_decide_each_bodys_world(tmp_path):
    folder = msl_format.write_folder(load_task(WORLDS / "three_blocks"), tmp_path / "m", step=0.01)
    (folder / "CollisionPairs").write_text("2 1 2\n")
    task = load_task(folder)
    scene = part_probe.Scene(task)
    assert "part1" not in scene.world({}, "part0").names and "part2" not in scene.world({}, "part0").names
    assert "part2" in scene.world({}, "part1").names and "part0" not in scene.world({}, "part1").names
    plan = object_planner.plan(task, task_planner.plan(task).steps, time_budget_s=20.0, seed=0)
    assert plan.success and [p.part for p in plan.paths] == ["part0", "part1", "part2"], plan.message
