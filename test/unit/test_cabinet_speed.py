"""make_task's cabinet within its time limit (issue 27): the shortcuts give the answers the full
checks give, on the real FurnitureBench cabinet. Rays test only the triangles near their line;
a yaw's pushers are made once; a release's holds out of every torso's reach are passed over; a
carry's sweep is checked on reused objects and built only when it is clear."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from cabinet_models import FETCHED, ROD_OUT, cabinet_on_table

from pr2_assembly.authoring import carry_sweep, push_release
from pr2_assembly.authoring.assembly_placement import assembled_goals, goal_obstruction
from pr2_assembly.authoring.carry_sweep import arm_sweep, arm_sweeps
from pr2_assembly.authoring.grasp_holds import single_holds
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.model.task import Push
from pr2_assembly.robot.gripper import _moller_trumbore, ray_hits

pytestmark = pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
DOOR, BODY = "cabinet_door_right", "cabinet_body"


@pytest.fixture(scope="module")
def cabinet():
    sources, model, turned, reach = cabinet_on_table()
    goals = {xy: assembled_goals(sources, turned, model.surface, xy) for xy in ((0.45, 0.04), (0.61, 0.0))}
    return model, reach, goals


def test_a_ray_hits_what_the_full_test_hits_bit_for_bit(cabinet):
    """Rays from the surface of each real part (along and against its normal, along an axis and
    slanted): the hits of the triangles near the line are those of every triangle, same bits."""
    model, _, _ = cabinet
    rng = np.random.default_rng(0)
    for part in model.parts.values():
        triangles = np.asarray(part.mesh.triangles)
        points, faces = trimesh.sample.sample_surface(part.mesh, 25, seed=0)
        for k, (point, face) in enumerate(zip(points, faces)):
            normal = part.mesh.face_normals[face]
            for direction in (-normal, normal, np.eye(3)[k % 3], rng.normal(size=3)):
                origin = point - 1e-6 * normal
                fast = ray_hits(triangles, origin, direction)
                full = _moller_trumbore(triangles, origin, direction)
                assert np.array_equal(fast[1], full[1]) and np.array_equal(fast[0], full[0])


def test_the_pushers_of_a_yaw_are_made_once_and_are_the_same_grasps(cabinet):
    model, _, goals = cabinet
    part = model.parts[DOOR]
    near, far = (goals[xy][DOOR] for xy in ((0.45, 0.04), (0.61, 0.0)))
    first = push_release._pushers(part, near, ROD_OUT)
    assert push_release._pushers(part, far, ROD_OUT) is first  # the same rotation, moved
    fresh = [push_release.push_grasp(part, near, ROD_OUT, *p) for p in push_release.HOME_PUSHERS]
    assert [g.tool_in_part.tobytes() for _, g in first[::2]] == [g.tool_in_part.tobytes() for g in fresh]
    assert [side for side, _ in first[:2]] == ["right", "left"]


def test_the_first_hold_at_a_release_is_the_one_the_full_checks_find(cabinet):
    """At the front row (x 0.45 m) the right door let go 5 cm out on its rod has one hold of
    dozens: passing over those out of reach finds the same, and none where none works."""
    model, reach, goals = cabinet
    part, goal = model.parts[DOOR], goals[(0.45, 0.04)][DOOR]
    obstruction = goal_obstruction(model.kept, model.parts, goals[(0.45, 0.04)], DOOR, 1e-3, before=(BODY,))
    holds = push_release.release_holds(part, goal, single_holds(part, goal))
    torsos = reach.torsos(goal)
    found = []
    for cm in (3, 5, 6):
        release = Push(ROD_OUT, cm / 100).release(goal)
        works = (h for h in holds if push_release._releases(reach, h, release, obstruction, torsos))
        full = next(works, None)
        assert push_release._first_releasing(reach, holds, release, obstruction, torsos) is full
        found.append(full is not None)
    assert found[0] is False and any(found) and len(holds) > 50


def test_a_checked_sweep_is_the_first_clear_one_built_afresh(cabinet):
    """The carry of the right door from 25 cm to the robot's right to its release: the sweep
    accepted on reused objects is the first clear one of all sweeps, as new objects."""
    model, reach, goals = cabinet
    part, goal = model.parts[DOOR], goals[(0.45, 0.04)][DOOR]
    release = Push(ROD_OUT, 0.05).release(goal)
    pick = release.copy()
    pick[1, 3] -= 0.25
    body = Obstruction.of([(model.parts[BODY].mesh, goals[(0.45, 0.04)][BODY])])
    compared, rejected = 0, 0
    for hold in single_holds(part, pick)[:6]:
        side, grasp = hold.grasps[0]
        every = list(arm_sweeps(reach, side, grasp, pick, release))
        for clear in (lambda objects: not body.hits(objects), lambda objects: True):
            expected = next((s for s in every if clear(s)), None)
            found = arm_sweep(reach, side, grasp, pick, release, clear)
            assert (found is None) == (expected is None)
            rejected += sum(not clear(s) for s in every)
            if found is not None:
                compared += 1
                poses = [(o.getTranslation().tolist(), o.getRotation().tolist()) for o in found]
                assert poses == [(o.getTranslation().tolist(), o.getRotation().tolist()) for o in expected]
                assert not any(o is p for o in found[:3] for p in carry_sweep._MOVED.get(side, ()))
    assert compared and rejected
