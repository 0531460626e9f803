"""What keeps ``bench scale``'s stages from growing with the furniture (issue 28 item 4): the
layout's remembered IK answers (:meth:`pr2_assembly.authoring.grasp_reach.ReachModel.solves`),
reach verdicts (in either order of the IK and the gripper check) and fixed-layer gripper
verdicts, and a base station search's remembered IK tracks and arm checks
(:attr:`pr2_assembly.base_planning.placement.StepReach.memo`) are the uncached answers; the
reach bound skips only torsos the IK would fail; a pick-drive-place search stops spending OMPL
budgets on held drives that fail (:class:`pr2_assembly.base_planning.held_drives.DriveBudget`)."""

from __future__ import annotations

import dataclasses

import numpy as np
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.authoring.assembled_model import work_surface
from pr2_assembly.authoring.grasp_holds import Hold, all_proposals, single_holds
from pr2_assembly.authoring.grasp_reach import ORDER_SCORE, PRE_GRASP_M
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.authoring.station_reach import StationReach
from pr2_assembly.base_planning import held_drives, placement
from pr2_assembly.model import load_task
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.robot.gripper import offset_along_approach, torso_pose


def _reach() -> StationReach:
    scene = load_task(WORLDS / "island_table")
    surface, _ = work_surface(scene)
    return StationReach(torso_pose(scene), surface.lower, surface.upper, scene.workspace)


def test_a_remembered_ik_answer_is_the_fresh_solve():
    reach, rng = _reach(), np.random.default_rng(3)
    targets = [pose_from_xyzrpy([*rng.uniform((0.3, -0.6, -0.5), (0.9, 0.6, 0.5)), *rng.uniform(-3, 3, 3)])
               for _ in range(200)]  # fmt: skip
    fresh = [(side, reach.kin[side].ik(t).success) for t in targets for side in ("right", "left")]
    asked = [(side, reach.solves(side, t)) for t in targets for side in ("right", "left")]
    again = [(side, reach.solves(side, t.copy())) for t in targets for side in ("right", "left")]
    assert asked == fresh == again
    assert 0 < sum(ok for _, ok in fresh) < len(fresh)  # both answers were asked for
    assert len(reach._solved) == len(fresh)  # the second round solved nothing


def test_holds_at_grid_points_are_those_of_a_model_that_remembers_nothing():
    task = load_task(WORLDS / "bookshelf")
    part = task.part("shelf_1")
    holds = single_holds(part, part.initial, part.goal)[:12]
    assert holds and all_proposals(part)
    cached, fresh, empty = _reach(), _reach(), Obstruction.of([])
    asked = []
    fresh.solves = lambda side, target: asked.append(side) or fresh.kin[side].ik(target).success
    found = 0
    for x in (0.45, 0.55):
        for y in np.arange(-0.5, 0.51, 0.1):  # one edge's stations see every y alike
            pose = part.initial.copy()
            pose[:2, 3] = x, y
            working = [h.grasps for h in cached.working(pose, holds, empty)]
            assert working == [h.grasps for h in fresh.working(pose, holds, empty)]
            found += len(working)
    assert found > 0  # holds that work were found, not only failures
    assert len(cached._solved) < 0.5 * len(asked)  # most answers were remembered


def test_a_pick_drive_place_search_stops_spending_drives_that_fail():
    calls = []

    def drive(held, start, goal):  # every drive fails, as from a pick where the part is hemmed in
        calls.append(goal)
        return None if goal != "works" else ("trajectory", 0.1)

    budget = held_drives.DriveBudget(drive)
    for pick in range(10):
        drives = budget.from_pick()
        tried = 0
        while not drives.exhausted:
            drives(None, pick, "fails")
            tried += 1
        assert tried == (held_drives.PICK_DRIVE_FAILURES if pick < 4 else 0)  # 12 = 4 picks x 3
    assert budget.failed == len(calls) == held_drives.STEP_DRIVE_FAILURES
    fresh = held_drives.DriveBudget(drive).from_pick()
    assert fresh(None, 0, "fails") is None and fresh(None, 0, "works") == ("trajectory", 0.1)
    assert fresh.failed == 1 and not fresh.exhausted  # a drive that plans costs nothing


def test_a_reposed_gripper_hits_what_a_fresh_one_hits():
    task = load_task(WORLDS / "bookshelf")
    part, reach, rng = task.part("shelf_1"), _reach(), np.random.default_rng(5)
    others = [(p.mesh, p.goal) for p in task.parts if p.name != "shelf_1"]
    obstruction = Obstruction.of(others)
    holds = single_holds(part, part.initial, part.goal)[:8]
    answers = []
    for _ in range(40):  # poses round the goal, among the other boards: both answers asked for
        pose = part.goal.copy()
        pose[:3, 3] += rng.uniform(-0.2, 0.2, 3)
        for hold in holds:
            (_, grasp), *_ = hold.grasps
            fresh = not obstruction.hits(reach.gripper_at(pose, grasp))
            assert reach.gripper_clear(pose, grasp, obstruction) == fresh
            old = any(all(reach._ik(t, s, pose, g) for s, g in hold.grasps) for t in reach.torsos(pose))
            old = old and all(not obstruction.hits(reach.gripper_at(pose, g)) for _, g in hold.grasps)
            assert reach.holds(hold, pose, obstruction) == old
            answers.append(fresh)
    assert 0 < sum(answers) < len(answers)


def test_the_reach_bound_skips_only_torsos_the_ik_finds_out_of_reach():
    task = load_task(WORLDS / "bookshelf")
    part, reach, rng = task.part("shelf_1"), _reach(), np.random.default_rng(7)
    holds = single_holds(part, part.initial, part.goal)[:6]
    skipped = kept = 0
    for _ in range(12):  # poses over and beyond the island: near stations and far ones
        pose = part.goal.copy()
        pose[:3, 3] += rng.uniform((-0.6, -0.9, -0.3), (0.6, 0.9, 0.3))
        torsos = reach.torsos(pose)
        within = reach._within_reach(pose, torsos, holds)
        for hold in holds:
            ((side, grasp),) = hold.grasps
            for inv, near in zip(torsos, within[side, id(grasp)]):
                tool = pose @ grasp.tool_in_part
                solved = reach.kin[side].ik(inv @ tool).success
                pre = reach.kin[side].ik(inv @ offset_along_approach(tool, PRE_GRASP_M)).success
                assert near or not (solved and pre)  # a skipped torso never reached both
                skipped, kept = skipped + (not near), kept + bool(near)
    assert skipped > 0 and kept > 0


def test_a_layered_obstruction_answers_as_the_whole_and_remembers_its_fixed_layer():
    task = load_task(WORLDS / "bookshelf")
    part, reach, rng = task.part("shelf_1"), _reach(), np.random.default_rng(11)
    others = [(p.mesh, p.goal) for p in task.parts if p.name != "shelf_1"]
    whole = Obstruction.of(others)
    fixed, moving = Obstruction.of(others[:2]), Obstruction.of(others[2:])
    holds = single_holds(part, part.initial, part.goal)[:8]
    poses = [part.goal.copy() for _ in range(30)]
    for pose in poses:  # round the goal, among the other boards: both answers asked for
        pose[:3, 3] += rng.uniform(-0.2, 0.2, 3)
    answers = []
    for _ in range(2):  # the second round from the fixed layer's memory
        layered = Obstruction.layered(fixed, moving)
        for pose in poses:
            for hold in holds:
                ((_, grasp),) = hold.grasps
                answers.append(reach.gripper_clear(pose, grasp, layered))
                assert answers[-1] == (not whole.hits(reach.gripper_at(pose, grasp)))
    assert 0 < sum(answers) < len(answers)
    assert len(fixed.verdicts) == len(poses) * len({id(h.grasps[0][1]) for h in holds})


def test_a_part_laid_at_a_pose_asked_before_solves_no_ik_again():
    task = load_task(WORLDS / "bookshelf")
    part, reach = task.part("shelf_1"), _reach()
    holds = single_holds(part, part.initial, part.goal)[:12]
    pose = part.initial.copy()
    pose[:2, 3] = 0.5, 0.1
    first = reach.working(pose, holds, Obstruction.of([]))
    solved = len(reach._solved)
    again = [Hold(h.grasps) for h in holds]  # an identical part's holds: new holds, same grasps
    assert [h.grasps for h in reach.working(pose, again, Obstruction.of([]))] == [h.grasps for h in first]
    assert first and len(reach._solved) == solved and reach._reach_memo


def test_a_step_search_remembers_its_tracks_and_arm_checks_with_the_same_answers():
    task = load_task(WORLDS / "island_table")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    near = placement.StepReach(task, step).near
    stations = [r for r in placement.candidates(task, step, task.robot) if near(r)][:5]
    back = pose_from_xyzrpy([-0.6, 0, 0, 0, 0, 0])  # the same stations 60 cm back: out of reach
    stations += [dataclasses.replace(r, base_pose=r.base_pose @ back) for r in stations]
    margins = (placement.STATION_MARGIN_M, None)

    def labels(memo=None):
        reach = placement.StepReach(task, step, False, poses, memo=memo)
        return [reach.label(task, robot, margin, arms=True) for robot in stations for margin in margins]

    memo = {}
    remembered = labels(memo)
    asked = len(memo)
    assert remembered == labels()  # a search that remembers nothing
    assert labels(memo) == remembered and len(memo) == asked  # the second search asks nothing new
    assert "" in remembered and len(set(remembered)) > 1  # stations that reach and one that does not


def test_holds_checked_gripper_first_are_those_checked_ik_first():
    task = load_task(WORLDS / "bookshelf")
    part, rng = task.part("shelf_1"), np.random.default_rng(13)
    obstruction = Obstruction.of([(p.mesh, p.goal) for p in task.parts if p.name != "shelf_1"])
    holds = single_holds(part, part.initial, part.goal)[:8]
    ik_first, clear_first = _reach(), _reach()
    found = []
    for _ in range(20):  # round the goal, among the other boards: both checks fail somewhere
        pose = part.goal.copy()
        pose[:3, 3] += rng.uniform(-0.2, 0.2, 3)
        ik_first._clear_first, clear_first._clear_first = -ORDER_SCORE, ORDER_SCORE  # kept each pose
        working = [h.grasps for h in ik_first.working(pose, holds, obstruction)]
        assert working == [h.grasps for h in clear_first.working(pose, holds, obstruction)]
        found.append(len(working))
    assert 0 < sum(found) < len(found) * len(holds)
