"""The caches of the layout and station searches answer as the uncached code does, and
make_task's time limit stops a search inside one placement (issue 27 item 6, issue 28 item 4).

Cached: the FCL geometry of the obstructions that every candidate pose of make_task's layout
checks the open gripper against (:func:`pr2_assembly.model.collision.shared_geometries`), the
removal sweeps' probes of the exact surfaces (one a part, not one a direction), and the base
planner's arm-collision scene, re-stood at every candidate station
(:meth:`pr2_assembly.object_planning.ArmScene.stand`).
"""

from __future__ import annotations

import logging
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from pr2_assembly import task_planning
from pr2_assembly.authoring import progress as progress_module
from pr2_assembly.authoring.grasp_holds import all_proposals, single_holds
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.progress import Progress, TimeLimitError, finished, running
from pr2_assembly.authoring.reach_checks import Obstruction
from pr2_assembly.base_planning import placement
from pr2_assembly.model import PACKAGE_ROOT, Part, load_task
from pr2_assembly.model.collision import CollisionBody, posed_objects, shared_geometries
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.robot.gripper import torso_pose
from pr2_assembly.task_planning import removal_order


@pytest.fixture(scope="module")
def table():
    return load_task(PACKAGE_ROOT / "worlds" / "table")


def _gripper_poses(reach: ReachModel, part, count: int, seed: int) -> list:
    """Open grippers (FCL objects) of the part's proposals at seeded poses round its goal."""
    rng = np.random.default_rng(seed)
    grasps = all_proposals(part)[:4]
    found = []
    for _ in range(count):
        shift = pose_from_xyzrpy((*rng.uniform(-0.08, 0.08, 3), 0, 0, rng.uniform(-np.pi, np.pi)))
        found += [reach.gripper_at(part.goal @ shift, g) for g in grasps]
    return found


def test_an_obstruction_on_shared_geometry_hits_what_freshly_built_bodies_hit(table):
    reach = ReachModel(torso_pose(table))
    bodies = [(p.mesh, p.goal) for p in table.parts] + [(o.mesh, o.pose) for o in table.obstacles]
    shared = Obstruction.of(bodies)
    fresh = Obstruction([CollisionBody(mesh, pose) for mesh, pose in bodies])  # uncached BVHs
    answers = [(shared.hits(g), fresh.hits(g)) for p in table.parts for g in _gripper_poses(reach, p, 6, 1)]
    assert all(a == b for a, b in answers)
    assert {a for a, _ in answers} == {True, False}  # both answers were asked for


def test_shared_geometry_is_built_once_a_mesh_and_padding_and_posed_like_a_body(table):
    part = table.parts[0]
    first = shared_geometries(part.mesh)
    again = shared_geometries(part.mesh.copy())  # equal content, another object
    assert again is first
    assert shared_geometries(part.mesh, 0.01) is not first
    pose = pose_from_xyzrpy((0.3, -0.2, 0.8, 0.1, 0.2, 0.3))
    body = CollisionBody(part.mesh, pose)
    for posed, built in zip(posed_objects(part.mesh, pose), body.objects):
        assert np.allclose(posed.getTranslation(), built.getTranslation(), atol=0.0)
        assert np.allclose(posed.getRotation(), built.getRotation(), atol=0.0)


def test_the_removal_sweeps_give_the_same_blocking_graph_with_their_probes_reused():
    task = load_task(PACKAGE_ROOT / "worlds" / "screwed_table")
    model = task_planning.disassembly.AssemblyModel(task).build()
    reference = task_planning.disassembly.AssemblyModel(task)
    original = reference._surface_check

    def uncached(part, direction, screws=None):  # a fresh probe and fresh worlds every direction
        reference._probes.clear()
        reference._owner_worlds.clear()
        return original(part, direction, screws)

    reference._surface_check = uncached
    reference.build()
    assert model.block_parts == reference.block_parts
    assert model.block_obstacles == reference.block_obstacles


def test_a_restood_arm_scene_answers_as_a_fresh_one_at_every_candidate_station():
    task = load_task(PACKAGE_ROOT / "worlds" / "island_table")
    step = task_planning.plan(task).steps[0]
    poses = {p.name: p.initial for p in task.parts}
    reach = placement.StepReach(task, step, False, poses)
    stations = [r for r in placement.candidates(task, step, task.robot) if reach.near(r)][:16]
    restood = [reach.label(task, r, None, arms=True) for r in stations]
    fresh = []
    for robot in stations:
        reach.scenes.clear()  # built again, as before the cache
        reach.memo.clear()  # and its tracks and arm checks asked again (StepReach.memo)
        fresh.append(reach.label(task, robot, None, arms=True))
    assert restood == fresh
    assert "" in restood and len(set(restood)) > 1  # stations that reach and one that does not


def _slow_pose_holds(table):
    """A part of the table world and the holds of one arm at its goal."""
    part = max(table.parts, key=lambda p: len(single_holds(p, p.goal)))
    return part, single_holds(part, part.goal)


def test_the_time_limit_stops_inside_one_pose_of_a_placement(table):
    reach = ReachModel(torso_pose(table))
    part, holds = _slow_pose_holds(table)
    assert len(holds) > 1
    limit = Progress(None)
    limit.stage("placing the assembly: yaw 0 deg (0 tried)")
    limit.limit_s = 0.0  # spent once the placement has begun
    token = running(limit)
    asked = []
    original = reach.holds
    reach.holds = lambda *args, **kw: asked.append(1) or original(*args, **kw)
    try:
        with pytest.raises(TimeLimitError, match="while placing the assembly: yaw 0 deg"):
            reach.working(part.goal, holds, Obstruction())
    finally:
        finished(token)
    assert not asked  # stopped before the first hold, not after the pose's last


def test_the_grasp_proposals_of_a_fine_mesh_beat_and_stop_at_the_time_limit(monkeypatch, caplog):
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.03)  # not proposed before
    part = Part("ball", mesh, "meshes/ball.stl", np.eye(4), np.eye(4), 0.1)
    monkeypatch.setattr(progress_module, "HEARTBEAT_S", 0.0)
    beats = Progress(None)
    beats.stage("placing the assembly: yaw 0 deg (0 tried)")
    beats.tick("at x 0.60 y 0.00 m")
    token = running(beats)
    try:
        with caplog.at_level(logging.INFO, logger="pr2_assembly.make_task"):
            all_proposals(part)
    finally:
        finished(token)
    assert any("at x 0.60 y 0.00 m, grasp sample 1/" in r.getMessage() for r in caplog.records)
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.031)
    other = Part("ball2", ball, "meshes/ball2.stl", np.eye(4), np.eye(4), 0.1)
    token = running(Progress(0.0))
    try:
        with pytest.raises(TimeLimitError):
            all_proposals(other)
    finally:
        finished(token)


def _stub_model(free: int):
    """An assembly model of ``free`` parts that leave upward freely and two, ``a`` and ``b``,
    each blocked along both of its directions by the other (as interpenetrating legs are)."""
    model = task_planning.disassembly.AssemblyModel(task=None)
    names = [f"leg_{k}" for k in range(free)]
    for name in names:
        model.block_parts[name] = [frozenset(), frozenset(names) - {name}]
        model.block_obstacles[name] = [frozenset(), frozenset()]
    model.block_parts.update(a=[frozenset("b"), frozenset("b")], b=[frozenset("a"), frozenset("a")])
    model.block_obstacles.update(a=[frozenset(), frozenset()], b=[frozenset(), frozenset()])
    model.dependents = {name: set() for name in model.block_parts}
    model.fastened = {name: set() for name in model.block_parts}
    # on nothing but the floor: no group of parts to stand (task_planning.standing)
    model.support = {name: SimpleNamespace(owners=(), confiners={}) for name in model.block_parts}
    return model


def test_two_parts_that_lock_each_other_end_the_search_at_once():
    model = _stub_model(free=24)  # 2^24 orders of the free parts were tried before
    assert removal_order.locked_sets(model) == [frozenset("ab")]
    calls = []
    removal = model.removal
    model.removal = lambda name, state: calls.append(name) or removal(name, state)
    result = removal_order.disassemble(model, sorted(model.block_parts), deadline=np.inf)
    assert not result.success
    assert set(result.stuck) == {"a", "b"}
    assert result.stuck["a"] == "blocked along every direction by b"
    assert len(calls) <= 2


def test_parts_that_lock_nothing_keep_their_order():
    model = _stub_model(free=5)
    del model.block_parts["b"], model.block_obstacles["b"], model.dependents["b"], model.fastened["b"]
    model.block_parts["a"] = [frozenset(), frozenset()]
    assert removal_order.locked_sets(model) == []
    result = removal_order.disassemble(model, sorted(model.block_parts))
    assert result.success and [name for name, _ in result.removals] == sorted(model.block_parts)[::-1]
