"""A squeeze is kept along the carry: the object planner's paths for a squeezed part stay at
orientations where the squeeze holds it (``squeeze_carries``), on the life-size FurnitureBench
square-table leg with the squeezes make_task writes for it; the arm planner refuses a path
that tilts it out of the hold."""

from __future__ import annotations

import numpy as np
import pytest
from life_size_leg import TABLE_TOP_M, WORLDS, squeezed_leg_task

from pr2_assembly import arm_planning, object_planning
from pr2_assembly.arm_planning import hold_carry, squeeze_carries, squeeze_proposals
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.authoring.squeeze_holds import SQUEEZE_MU
from pr2_assembly.model import Obstacle, Part, Task
from pr2_assembly.model.geometry import translation
from pr2_assembly.model.plan_types import PartPath, Step
from pr2_assembly.model.shapes import boxes_mesh
from pr2_assembly.object_planning import reachability

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
TILT_RAD = np.radians(48.5)  # seed 1002's worst tilt of leg 1 in the transfer (bench "sq4")


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation by ``angle`` (rad) about the unit ``axis`` (3,)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    pose = np.eye(4)
    pose[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return pose


@pytest.fixture(scope="module")
def squeezed_leg():
    """The life-size leg 1 upright on a table in front of the robot, with make_task's squeezes
    (read back as the loader reads them), and the squeeze proposal each one came from."""
    task, holds, entries = squeezed_leg_task()
    names = {f"s{k}": dict(h.grasps)["right"].name for k, h in enumerate(holds[: len(entries)])}
    return task, names


def _source(squeeze_name: str, names: dict, mesh):
    """The make_task squeeze proposal a written squeeze's right pad came from."""
    index = int(names[squeeze_name].split("_")[1])
    return squeeze_proposals(mesh)[index]


def test_a_tilted_squeezed_leg_is_rejected_and_an_upright_one_accepted(squeezed_leg):
    task, names = squeezed_leg
    leg = task.part("leg")
    assert leg.squeezes
    for hold in leg.squeezes:
        carry = hold_carry(leg, hold)
        axis = (leg.initial[:3, :3] @ hold.right.normal)[:3]
        tilted = leg.initial.copy()
        tilted[:3, :3] = _rotation_about(axis, TILT_RAD)[:3, :3] @ leg.initial[:3, :3]
        squeeze = _source(hold.name, names, leg.mesh)
        for pose, holds in ((leg.initial, True), (leg.goal, True), (tilted, False)):
            assert squeeze_carries(squeeze, leg.mass, SQUEEZE_MU, pose[None, :3, :3]) is holds
            assert carry(pose[:3, :3], pose[:3, 3]) is holds  # the written hold judges alike
        rng = np.random.default_rng(0)  # and agrees with make_task's verdict at any orientation
        for _ in range(200):
            q = rng.normal(size=4)
            rotation = _rotation_about(q[:3] / np.linalg.norm(q[:3]), rng.uniform(0, np.pi))[:3, :3]
            assert carry.holds(rotation) is squeeze_carries(squeeze, leg.mass, SQUEEZE_MU, rotation)


def test_the_object_planners_carrier_rejects_the_tilt(squeezed_leg):
    task, _names = squeezed_leg
    leg = task.part("leg")
    fixed = [leg.initial, leg.goal]
    found = reachability.carriers(task, "leg", fixed)
    assert found and all(c.squeeze is not None for c in found)
    for carrier in found:
        hold = arm_planning.held_squeeze(leg, carrier.grasps)
        axis = leg.initial[:3, :3] @ hold.right.normal
        tilted = leg.initial.copy()
        tilted[:3, :3] = _rotation_about(axis, TILT_RAD)[:3, :3] @ leg.initial[:3, :3]
        upright = carrier.filter(task)
        assert upright.pose_ok(leg.initial) and not upright.pose_ok(tilted)
        assert carrier.planning_filter(task, fixed) is not None
        assert carrier.planning_filter(task, [leg.initial, tilted]) is None  # cannot hold there
    fallback = reachability.squeeze_filter(task, "leg", fixed)
    assert fallback is not None and fallback.first_slip(np.array(fixed)) is None


def test_the_object_planners_path_keeps_the_squeeze_holding(squeezed_leg):
    task, _names = squeezed_leg
    leg = task.part("leg")
    # over a 12 cm wall between pick and goal: the transfer must search, not slide straight
    box = ((0.3, 0.02, 0.12), (0.57, 0.11, TABLE_TOP_M + 0.06))
    wall = Obstacle("wall", boxes_mesh([box]), "", np.eye(4))
    goal = translation(-0.1, 0.25, 0.0) @ leg.initial
    leg = Part("leg", leg.mesh, "", leg.initial, goal, leg.mass, squeezes=leg.squeezes)
    walled = Task("squeeze", WORLDS, (leg,), (*task.obstacles, wall), None, task.robot)
    step = Step("leg", "build", leg.initial, goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    plan = object_planning.plan(walled, [step], seed=1, time_budget_s=8.0)
    assert plan.success, plan.message
    (path,) = plan.paths
    assert max(p[2, 3] for p in path.poses) > leg.initial[2, 3] + 0.12  # it went over the wall
    carriers = [hold_carry(leg, h) for h in leg.squeezes]
    assert any(c.first_slip(path.poses) is None for c in carriers)  # one squeeze holds all along


def test_the_arm_planner_refuses_a_path_that_tilts_the_squeeze_out(squeezed_leg):
    task, _names = squeezed_leg
    leg = task.part("leg")
    hold = leg.squeezes[0]
    axis = leg.initial[:3, :3] @ hold.right.normal
    up = translation(0, 0, 0.10) @ leg.initial
    tilted = up.copy()
    tilted[:3, :3] = _rotation_about(axis, TILT_RAD)[:3, :3] @ up[:3, :3]
    poses = np.array([leg.initial, up, tilted, up, leg.initial])
    step = Step("leg", "build", leg.initial, leg.initial, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    path = PartPath("leg", poses, ("transfer",) * len(poses), 0.0, 0.0, 0.0, 0.0)
    plan = arm_planning.plan(task, [step], [path], seed=0, time_budget_s=5.0)
    assert not plan.success
    assert "the squeeze does not hold leg" in plan.message, plan.message
