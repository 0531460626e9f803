"""The FurnitureBench drawer's top container from its rest to its release (issue 27 at scale 1).

Three general rules, each measured on the real drawer at make_task's first placement at yaw 0
(worlds/table; it opens along +y), where the top container is held by its front panel above
and below (its only hold that lets it go where it rests on the box) and let go 2 cm short:

- the bottom container, pushed home before it, stands at its goal for the steps after its own
  (object planning left it at its release, 7 cm out, in the way of the lower finger);
- the gripper lets go only 1 cm wider than the part when the approach's 2 cm opening drives
  the lower finger, 4 cm over the table, into the table on its way back;
- a rest the simulator's part rolls out of is not used (upside down and tilted on its front
  panel's edge and its knob, it rolled off the table).

Skipped without the FurnitureBench files.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_furniture_bench import pytestmark as _fetched  # noqa: F401  (the same skip rule)

from pr2_assembly.model.geometry import pose_from_xyzrpy

TOP, BOTTOM = "drawer_container_top", "drawer_container_bottom"
UPSIDE_DOWN = (0.409175, -0.196713, 0.657506, np.pi, 0.347468, -np.pi / 2)
"""Where make_task laid the top container before the rest rule (task.yaml's xyz rpy): upside
down, tilted 0.35 rad, rest probability 0.03."""
ON_ITS_BACK = (0.400925, -0.294950, 0.641200, 0.0, 0.0, -np.pi / 2)
"""Where it lies with the rule (rest probability 0.10)."""


@pytest.fixture(scope="module")
def drawer():
    """The assembled drawer at make_task's first placement at yaw 0, the top container's push
    (make_task's: its front-panel hold, 2 cm short) and the drawer as a task: every part at its
    goal but the top container, at its release."""
    from test_release_holds import drawer_at_first_placement

    from pr2_assembly.authoring.grasp_holds import holds_at
    from pr2_assembly.authoring.order_check import order_task
    from pr2_assembly.authoring.push_release import find_push

    model, goals, insertion, obstruction, bodies, reach = drawer_at_first_placement("drawer_carry")
    part, goal = model.parts[TOP], goals[TOP]
    choice = find_push(
        reach, part, goal, insertion, holds_at(part, goal, reach.torso_inv), obstruction, None, bodies
    )
    assert choice is not None and choice.push.distance_m == pytest.approx(0.02)
    initials = {**goals, TOP: choice.push.release(goal)}
    task = order_task(model.scene, model.parts, goals, initials, model.kept, Path("/tmp/drawer_carry"),
                      model.tolerance, model.overlaps)  # fmt: skip
    parts = tuple(replace(p, push=choice.push) if p.name == TOP else p for p in task.parts)
    return model, replace(task, parts=parts), choice


def test_a_part_pushed_home_is_at_its_goal_for_the_steps_after_it(drawer):
    from pr2_assembly.model.plan_types import Step
    from pr2_assembly.object_planning.object_planner import resting_after

    _, task, _ = drawer
    top = task.part(TOP)
    up = np.array([0.0, 0.0, 1.0])
    carried = Step(TOP, "build", top.initial, top.release, up, -up)  # as the pipeline sends it
    assert np.linalg.norm(top.release[:3, 3] - top.goal[:3, 3]) == pytest.approx(0.02)
    np.testing.assert_allclose(resting_after(task, carried), top.goal)
    parked = replace(carried, target=top.initial @ pose_from_xyzrpy((0.0, 0.1, 0.0, 0.0, 0.0, 0.0)))
    np.testing.assert_allclose(resting_after(task, parked), parked.target)  # sent elsewhere: stays
    bottom = task.part(BOTTOM)  # no push: where the step ends, as before
    placed = Step(BOTTOM, "build", bottom.initial, bottom.goal, up, -up)
    np.testing.assert_allclose(resting_after(task, placed), bottom.goal)


def _free_releases(planner, task, side: str, grasp, count: int = 120) -> list:
    """Distinct collision-free IK solutions (seeded) holding the top container at its release."""
    from pr2_assembly.arm_planning.held_carry import set_static
    from pr2_assembly.robot.arm_collision import CarriedPart
    from pr2_assembly.robot.gripper import gripper_poses_in_torso

    release = task.part(TOP).release
    kin, tool = planner.ctx.kin[side], gripper_poses_in_torso(task, release, grasp)
    set_static(planner, (side,))
    rng, found = np.random.default_rng(0), []
    for _ in range(count):
        result = kin.ik(tool, rng.uniform(np.maximum(kin.lower, -3.0), np.minimum(kin.upper, 3.0)))
        if result.success and all(np.max(np.abs(result.q - q)) > 0.05 for q in found):
            found.append(result.q)
    carried = CarriedPart(TOP, release, (side,))
    return [q for q in found if not planner.ctx.checker.check({side: (q, grasp.width)}, carried)]


def test_the_lower_finger_lets_go_narrower_where_the_full_opening_meets_the_table(drawer):
    from pr2_assembly.arm_planning import escape, release_escape
    from pr2_assembly.arm_planning.arm_planner import make_planner
    from pr2_assembly.robot.gripper import APPROACH_CLEARANCE_M, gripper_poses_in_torso, open_width

    _, task, choice = drawer
    side, grasp = choice.hold.grasps[0]
    lower_finger_z = (task.part(TOP).release @ grasp.tool_in_part)[2, 3] - grasp.width / 2
    assert 0.04 < lower_finger_z - 0.6 < 0.06  # 4 to 6 cm over the table top (z 0.6 m)
    planner = make_planner(task)
    planner.ctx.checker.set_part_pose(TOP, task.part(TOP).release)
    tool = {side: gripper_poses_in_torso(task, task.part(TOP).release, grasp)}
    starts = _free_releases(planner, task, side, grasp)
    assert len(starts) >= 5
    wide = [escape(planner.ctx, tool, {side: q}, {side: open_width(grasp)}, planner.torso) for q in starts]
    assert not any(f.success for f in wide)  # every branch: the opened finger meets the table
    assert all("work_table" in f.reason and "finger" in f.reason for f in wide)
    narrow = [release_escape(planner.ctx, tool, {side: q}, {side: grasp}, planner.torso) for q in starts]
    backed = [gaps for found, gaps in narrow if found.success]
    assert backed, "no branch backs out opened by half the clearance"
    assert all(g[side] == pytest.approx(grasp.width + APPROACH_CLEARANCE_M / 2) for g in backed)


def test_a_rest_the_simulator_rolls_out_of_is_not_used(drawer):
    from pr2_assembly.authoring.rest_stability import rest_key, stays
    from pr2_assembly.simulation import rest_drift

    model, _, _ = drawer
    part = model.parts[TOP]
    scene = model.surface.scene
    assert scene is not None and not scene.parts
    tilted, flat = pose_from_xyzrpy(UPSIDE_DOWN), pose_from_xyzrpy(ON_ITS_BACK)
    from pr2_assembly.authoring.release_support import release_tilt

    table = [(o.mesh, o.pose) for o in model.kept]
    assert release_tilt(part.mesh, tilted, table) == 0.0  # on the triangles it rests ...
    moved, turned = rest_drift(scene, part, tilted)
    assert moved > 0.1 and turned > 1.0  # ... as the simulator collides it, it rolls away
    moved, turned = rest_drift(scene, part, flat)
    assert moved < 1e-3 and turned < 0.01
    model.surface.rests.clear()
    assert not stays(part, tilted, model.surface)
    assert model.surface.rests[rest_key(part, tilted)] is False  # not asked again
    assert stays(part, flat, model.surface)
    assert stays(part, tilted, replace(model.surface, scene=None))  # no scene: not asked
