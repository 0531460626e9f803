"""The arm check of a station asks first the pose where the arm hit at the last station
(:meth:`StepReach._collision_free`): the verdict must be the full check's at every station.

worlds/two_tables' first step picked into its carry pose (a kept part: the pick half), at the
candidate stations whose IK follows both lines, in the search's order: the hinted verdicts
equal ``ArmScene.collisions(...).success`` over every pose, and some stations are decided by
the hinted pose alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from conftest import WORLDS

from pr2_assembly import task_planning
from pr2_assembly.base_planning import carry, placement
from pr2_assembly.model import load_task


def test_the_hinted_arm_check_is_the_full_check_at_every_station():
    task = load_task(WORLDS / "two_tables")
    step = task_planning.plan(task, method="verified").steps[0]
    poses = {p.name: p.initial for p in task.parts}
    carry_pose = next(carry._carries(task, poses, step))[1]
    pick_step = carry.halves(step, carry_pose, carry_pose)[0]
    reach = placement.StepReach(task, pick_step, True, poses, kept=True)
    lines = np.concatenate([reach.lift, reach.insert])
    stations = placement.candidates(task, pick_step, task.robot, carry.PICK_LATERALS_M)
    asked = decided_by_hint = 0
    for robot in stations[:400]:
        if not reach.near(robot):
            continue
        station = replace(task, robot=robot)
        for carrier in reach.carriers[:6]:
            lift, insert = reach._tracks(station, carrier)
            if not (lift.success and insert.success):
                continue
            scene = reach.arm_scene(task, robot)
            track = {s: np.vstack([lift.q[s], insert.q[s]]) for s in carrier.grasps}
            hint = reach._last_hit
            hinted = reach._collision_free(scene, lines, carrier, track)
            full = scene.collisions(pick_step.part, lines, carrier.grasps, track)
            assert hinted == full.success, (robot.base_pose[:2, 3], carrier.label)
            asked += 1
            if hint is not None and hint < len(lines):
                one = {s: q[hint : hint + 1] for s, q in track.items()}
                alone = scene.collisions(pick_step.part, lines[hint : hint + 1], carrier.grasps, one)
                decided_by_hint += int(not alone.success)
    assert asked > 20 and decided_by_hint > 0
