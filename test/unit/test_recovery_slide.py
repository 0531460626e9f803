"""A recovery's slide along the work surface (issue 26, :mod:`pr2_assembly.pipeline.slide`): the
real state where ``bench recover``'s slip left pinned_shelf's shelf_2 lying flat on the table
(seed 2 slip@2), with shelf_1 at its goal: the arm planner found no pick where it lies (the palm
hits the table), a short slide brings it where the pick screen finds picks."""

from __future__ import annotations

import dataclasses
import json
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import WORLDS

from pr2_assembly.arm_planning import scene_clearance
from pr2_assembly.arm_planning.grasp_load import one_arm_can_hold
from pr2_assembly.model import load_task
from pr2_assembly.model.collision import CollisionBody
from pr2_assembly.pipeline import Settings, parking, regrasp, stations
from pr2_assembly.pipeline import slide as sl

STATE = json.loads((Path(__file__).parent / "data" / "recover_states.json").read_text())[
    "pinned_shelf slip@2 seed 2"
]
PART = "shelf_2"


@lru_cache(maxsize=1)
def _found() -> tuple:
    """The slides of the recorded shelf (seed 0, shelf_1 placed before), planned once."""
    task, current, lying = _flat_shelf()
    return tuple(sl.slides(current, PART, lying, task.part(PART).goal, seed=0, placed={"shelf_1"}))


def _flat_shelf():
    """(task, the recovery's task with every part where it lies, where shelf_2 lies)."""
    task = load_task(WORLDS / STATE["world"])
    poses = {k: np.array(v) for k, v in STATE["poses"].items()}
    return task, stations.station_task(task, task.robot, poses), poses[PART]


def test_the_recorded_shelf_lies_flat_on_the_table():
    _task, current, lying = _flat_shelf()
    shelf = current.part(PART)
    points = trimesh.transform_points(shelf.mesh.vertices, lying)
    surface = parking.surface_lot(current)
    assert abs(points[:, 2].min() - surface.z) < 0.002  # on the table
    assert np.ptp(points[:, 2]) < 0.02  # flat: its 15 mm thickness is its height


def test_a_slide_brings_it_where_a_pick_reaches_it_and_its_goal():
    task, current, lying = _flat_shelf()
    goal = task.part(PART).goal
    found = _found()
    assert 0 < len(found) <= sl.MAX_SLIDES
    world = regrasp.scene_world(current, PART)
    for slide in found:
        assert slide.distance_m in sl.DISTANCES_M
        moved = slide.pose[:3, 3] - lying[:3, 3]
        assert np.allclose(moved, slide.distance_m * slide.direction, atol=1e-9)  # horizontal, as slid
        assert np.allclose(slide.pose[:3, :3], lying[:3, :3])  # turned as it lies
        assert slide.picks
        for grasp in slide.picks:
            assert regrasp.one_arm_reaches(current, grasp, (slide.pose, goal))
            assert one_arm_can_hold(current.part(PART), grasp, np.stack([slide.pose[:3, :3], goal[:3, :3]]))
            assert not scene_clearance(world, PART, grasp, [("slid", slide.pose)], padded=True)


def test_the_slide_stays_on_the_table_clear_of_its_edge_and_the_rack():
    _task, current, lying = _flat_shelf()
    shelf = current.part(PART)
    surface = parking.surface_lot(current)
    world = regrasp.scene_world(current, PART)
    body = CollisionBody(shelf.mesh)
    for slide in _found():
        centre = trimesh.transform_points([shelf.mesh.center_mass], slide.pose)[0, :2]
        assert np.all(centre >= np.asarray(surface.lower) + sl.COM_INSET_M - 1e-9)  # does not tip off
        assert np.all(centre <= np.asarray(surface.upper) - sl.COM_INSET_M + 1e-9)
        for travel in np.linspace(0.0, slide.distance_m, 11):
            probe = sl.slid_pose(lying, slide.direction, travel)
            probe[2, 3] += sl.LIFT_M
            body.set_pose(probe)
            assert not world.collides(body)  # the table's edge, the rack, shelf_1: none in the way
        points = trimesh.transform_points(shelf.mesh.vertices, slide.pose)
        assert points[:, 2].min() > surface.z - 0.002  # slid on the surface, not into it


def test_the_slide_is_the_same_for_the_same_seed_and_never_pulls_toward_the_robot():
    task, current, lying = _flat_shelf()
    goal = task.part(PART).goal
    first = _found()
    again = sl.slides(current, PART, lying, goal, seed=0, placed={"shelf_1"})
    assert [(s.distance_m, s.direction.tolist()) for s in first] == [
        (s.distance_m, s.direction.tolist()) for s in again
    ]
    away = lying[:2, 3] - np.asarray(task.robot.base_pose)[:2, 3]
    away /= np.linalg.norm(away)
    for direction in sl._directions(current, lying):
        assert np.isclose(np.linalg.norm(direction), 1.0) and direction[2] == 0.0
        assert np.degrees(np.arccos(np.clip(-(direction[:2] @ away), -1, 1))) > np.degrees(sl.PULL_ANGLE_RAD)


def test_the_slide_step_goes_from_where_it_lies_to_the_slid_pose():
    _task, current, lying = _flat_shelf()
    slide = _found()[0]
    step, path = sl.slide_step(PART, lying, slide)
    assert step.stage == "prepare" and step.part == PART
    assert np.allclose(step.start, lying) and np.allclose(step.target, slide.pose)
    assert np.allclose(path.poses[0], lying) and np.allclose(path.poses[-1], slide.pose)
    gaps = np.linalg.norm(np.diff(path.poses[:, :3, 3], axis=0), axis=1)
    assert np.all(gaps <= sl.SWEEP_STEP_M + 1e-9)
    pushing = sl.pusher_task(current, PART, lying, slide).part(PART)
    assert np.allclose(pushing.push.release(pushing.goal), pushing.initial)  # the push ends at the slid pose
    assert np.isclose(pushing.initial[2, 3] - lying[2, 3], sl.LIFT_M)


def test_one_closed_gripper_pushes_it_there_along_the_table():
    _task, current, lying = _flat_shelf()
    planned = []
    for slide in _found():
        motion = sl.slide_motion(current, PART, lying, slide, (0, 1.0, 1.0, {}))
        if not isinstance(motion, str):
            planned.append((slide, motion))
            break
    assert planned, "no slide of the recorded shelf has a push motion"
    slide, motion = planned[0]
    kinds = [s.kind for s in motion.segments]
    assert kinds[-4:] == ["move", "approach", "push", "retreat"]
    assert motion.segments[-4].gripper[0].position_m < 0.005  # the gripper closed before it pushes
    away = lying[:2, 3] - np.asarray(_task.robot.base_pose)[:2, 3]
    assert slide.direction[:2] @ away > -np.cos(sl.PULL_ANGLE_RAD) * np.linalg.norm(away)  # no pull
    joints = sl.end_joints(motion, {})
    assert joints and all(np.isfinite(v) for v in joints.values())


def test_after_the_slide_the_rest_is_replanned_from_where_it_came_to_rest(monkeypatch):
    from types import SimpleNamespace

    from pr2_assembly.pipeline import recovery, replanning
    from pr2_assembly.pipeline.report import StepReport

    _task, _current, lying = _flat_shelf()
    slide = _found()[0]
    step, _path = sl.slide_step(PART, lying, slide)
    rested = slide.pose.copy()
    rested[:2, 3] += 0.012  # friction left it 12 mm off the slid pose (as in the bench run)
    backend = SimpleNamespace(part_poses=lambda: {PART: rested})
    report = SimpleNamespace(
        steps=[StepReport(part=PART, stage="prepare"), StepReport(part=PART, stage="build")]
    )
    report.recoveries = [{"steps": [PART, PART]}]
    report.timings_s = {}
    run = SimpleNamespace(backend=backend, report=report, seed=3, progress=lambda _m: None, sliding="")
    run.settings = Settings()
    seen = {}

    def replan(run_, seed):
        seen.update(sliding=run_.sliding, seed=seed)
        return [SimpleNamespace(part=PART, stage="build")], [SimpleNamespace(arms=("left",))]

    monkeypatch.setattr(replanning, "replan", replan)
    monitor = recovery.Monitor({PART: lying}, (0.01, 0.1))
    _steps, _motions = recovery._after_slide(run, monitor, 1, step)
    assert seen == {"sliding": PART, "seed": 3 + recovery.RECOVERY_SEED_STRIDE}  # no second slide
    assert not run.sliding
    assert np.allclose(monitor.expected[PART], rested)  # judged from where it lies now
    assert [r.stage for r in report.steps] == ["prepare", "build"] and report.steps[1].planned
    assert report.recoveries[-1]["after_slide"] == [PART]
    assert len(report.recoveries) == 1  # part of the slide's own recovery, no entry of its own
    other = dataclasses.replace(step, reason="")
    assert recovery._after_slide(run, monitor, 1, other) is None  # only a slide is replanned after


def _bounded_run(settings, recoveries: int, timings_s: dict):
    from types import SimpleNamespace

    _task, _current, lying = _flat_shelf()
    report = SimpleNamespace(steps=[], recoveries=[{}] * recoveries, timings_s=timings_s, base_plan=None)
    backend = SimpleNamespace(part_poses=lambda: {PART: lying})
    run = SimpleNamespace(backend=backend, report=report, seed=0, sliding="", settings=settings)
    run.notes = []
    run.progress = run.notes.append
    return run, lying


@pytest.mark.parametrize(
    "settings, timings_s",
    [
        (Settings(run_time_limit_s=10.0), {"sim": 12.0}),  # 12 s of planning and simulation so far
        (Settings(time_limit_s=10.0), {"plan": 4.0, "sim": 7.0}),  # --time-limit given
    ],
)
def test_no_replan_after_a_slide_past_the_runs_time_limit(monkeypatch, settings, timings_s):
    """Past the wall limit the run ends with the cap's TIMEOUT: going on as planned instead of
    replanning would make the plan depend on the machine's speed."""
    from pr2_assembly.model.work_clock import WallCapError, is_wall_cap
    from pr2_assembly.pipeline import recovery, replanning

    run, lying = _bounded_run(settings, 1, timings_s)
    step, _path = sl.slide_step(PART, lying, _found()[0])
    monkeypatch.setattr(replanning, "replan", lambda *_a: pytest.fail("replanned past the run's bounds"))
    monitor = recovery.Monitor({PART: lying}, (0.01, 0.1))
    with pytest.raises(WallCapError, match=r"the run's time limit of 10\.0 s is spent") as caught:
        recovery._after_slide(run, monitor, 1, step)
    assert is_wall_cap(str(caught.value)) and "after_slide_s" not in run.report.recoveries[-1]


def test_a_replan_after_a_slide_is_part_of_the_slides_recovery():
    from pr2_assembly.pipeline import recovery

    # the slide's recovery was the last one allowed: its follow-up still runs, the next event's not
    run, _lying = _bounded_run(Settings(max_recoveries=1), 1, {})
    assert recovery._bounds_spent(run) == ""
    run.report.recoveries = [{}] * 2  # a second event's entry appended
    assert recovery._why_not(run, []) == "the run's 1 recoveries are spent"


def test_where_the_slid_shelf_came_to_rest_a_few_mm_off_the_same_screen_finds_its_picks():
    task, current, _lying = _flat_shelf()
    slide = _found()[0]
    rested = slide.pose.copy()
    rested[:2, 3] += [0.006, -0.006]  # friction left it 8 mm off (pinned_shelf seed 2: 8-12 mm)
    picks = sl.picks_where_it_lies(current, PART, rested, task.part(PART).goal, 0, {"shelf_1"})
    assert picks and all(g.name.startswith(sl.PICK_PREFIX) for g in picks)
    grown = sl.with_picks(current, PART, picks).part(PART)
    assert [g.name for g in grown.grasps[: len(picks)]] == [g.name for g in picks]  # tried first
    assert len(grown.grasps) == len(picks) + len(current.part(PART).grasps)


def test_the_plan_after_a_slide_starts_with_the_slide_and_picks_with_its_picks(monkeypatch):
    from types import SimpleNamespace

    from pr2_assembly.arm_planning.arm_types import ArmPlan
    from pr2_assembly.model.plan_types import ObjectPlan, Step
    from pr2_assembly.pipeline import replanning

    task, current, lying = _flat_shelf()
    slide = _found()[0]
    build = Step(PART, "build", lying, task.part(PART).goal, regrasp.UP.copy(), -regrasp.UP)
    seen = {}

    def plan_motions(run_, task_, steps_, seed_, poses_):
        seen.update(
            grasps=[g.name for g in task_.part(PART).grasps], start=steps_[0].start, lies=poses_[PART]
        )
        seen["q"] = dict(run_.arm_q)
        return (
            ObjectPlan(True, "", 0, paths=("build path",)),
            ArmPlan(True, "", 0, motions=("pick", "home")),
            "",
        )

    monkeypatch.setattr(replanning, "_plan_motions", plan_motions)
    run = SimpleNamespace(backend=SimpleNamespace(task=task), arm_q={"r_shoulder_pan_joint": 0.0})
    motion = SimpleNamespace(segments=())
    poses = {k: np.array(v) for k, v in STATE["poses"].items()}
    result = replanning._plan_after_slide(run, current, ([build], 0, PART), slide, (0, poses, motion))
    paths, arms, steps, why = result
    assert why == ""
    assert [s.stage for s in steps] == ["prepare", "build"] and steps[0].reason == sl.SLIDE_REASON
    assert arms.motions[0] is motion and arms.motions[1:] == ("pick", "home")
    assert paths.paths[0].planner == "slide" and paths.paths[1] == "build path"
    assert seen["grasps"][: len(slide.picks)] == [g.name for g in slide.picks]  # the slide's picks first
    assert np.allclose(seen["start"], slide.pose) and np.allclose(seen["lies"], slide.pose)
    assert run.arm_q == {"r_shoulder_pan_joint": 0.0}  # restored after planning from the slide's end
