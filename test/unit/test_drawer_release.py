"""The drawer end to end (issue 27 item 5): make_task's checks the planners also make.

The carry sweep starts where the arm planner starts (its first solutions at the pick) and is the
planners' arm model (padded primitives and the PR2 meshes of every link); a part let go short
of its goal must rest where it is let go (:mod:`pr2_assembly.authoring.release_support`); the
monitor judges a carry that a push follows against the release; the pusher may park the other
arm HOME first. Synthetic bodies only: fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import trimesh
from monitor_fakes import FakeMotion, FakeSegment, FakeStep

from pr2_assembly.arm_planning import first_solutions
from pr2_assembly.arm_planning.push_step import _parkings
from pr2_assembly.authoring.carry_sweep import arm_sweep, arm_sweeps, carry_poses
from pr2_assembly.authoring.grasp_reach import ReachModel
from pr2_assembly.authoring.release_support import MAX_TILT_RAD, release_tilt, supported
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.task import Grasp
from pr2_assembly.pipeline.monitor import Monitor
from pr2_assembly.robot.arm_collision import arm_shapes
from pr2_assembly.robot.robot_model import home

TORSO = pose_from_xyzrpy([-0.05, 0.0, 0.9, 0.0, 0.0, 0.0])  # torso_lift_link in the world (m)


def _grasp() -> Grasp:
    """From above: tool x (the approach) straight down onto the part's top."""
    return Grasp("g0", "left", pose_from_xyzrpy([0.0, 0.0, 0.05, 0.0, np.pi / 2, 0.0]), 0.03)


def _poses():
    pick = pose_from_xyzrpy([0.45, 0.25, 0.65, 0.0, 0.0, 0.0])
    goal = pose_from_xyzrpy([0.6, 0.0, 0.7, 0.0, 0.0, 0.0])
    return pick, goal


def test_the_carry_sweep_is_the_planners_arm_from_the_planners_first_solution():
    reach, (pick, goal), grasp = ReachModel(TORSO), _poses(), _grasp()
    kin = reach.kin["left"]
    first = reach.torso_inv @ pick @ grasp.tool_in_part
    start = first_solutions(kin, first)[0]  # the arm planner's first try (nearest HOME)
    sweep = next(arm_sweeps(reach, "left", grasp, pick, goal))
    shapes = arm_shapes("left")  # padded primitives and the meshes that reach outside them
    assert len(sweep) == len(shapes) * len(carry_poses(pick, goal))
    links = kin.link_poses(start, grasp.width)
    expected = TORSO @ links[shapes[0].link] @ shapes[0].offset
    np.testing.assert_allclose(sweep[0].getTranslation(), expected[:3, 3], atol=1e-9)
    # a start whose sweep is not clear is passed over, as the planner passes over its carry
    refused = []
    assert arm_sweep(reach, "left", grasp, pick, goal, lambda objects: bool(refused.append(1))) is None
    assert len(refused) == len(list(arm_sweeps(reach, "left", grasp, pick, goal))) >= 1


def _shelf_and_table(step: float):
    """A shelf ``step`` above a table (its top at z 0.605 m), its edge at y 0.10 m."""
    shelf = trimesh.creation.box((0.3, 0.2, step))
    table = trimesh.creation.box((1.0, 1.0, 0.02))
    return [
        (shelf, pose_from_xyzrpy([0.0, 0.0, 0.605 - step / 2, 0, 0, 0])),
        (table, pose_from_xyzrpy([0.0, 0.0, 0.595 - step, 0, 0, 0])),
    ]


@pytest.mark.parametrize(
    ("y", "step", "tilt"),
    [
        (0.0, 0.005, 0.0),  # on the shelf
        (0.08, 0.005, 0.0),  # its centre 2 cm inside the edge
        (0.14, 0.005, np.arctan2(0.005, 0.09)),  # past the edge: tips onto the table 5 mm below
        (0.14, 0.03, np.arctan2(0.03, 0.09)),  # ... 3 cm below: too far to be pushed home
    ],
)
def test_a_released_part_tips_about_the_edge_its_centre_lies_past(y, step, tilt):
    part = trimesh.creation.box((0.1, 0.1, 0.04))  # its corners are its only vertices
    pose = pose_from_xyzrpy([0.0, y, 0.605 + 0.02, 0, 0, 0])  # on the shelf's top, 10 cm wide
    assert release_tilt(part, pose, _shelf_and_table(step)) == pytest.approx(tilt, abs=0.01)
    assert supported(part, pose, _shelf_and_table(step)) is bool(tilt <= MAX_TILT_RAD)
    assert release_tilt(part, pose + _up(0.5), _shelf_and_table(step)) == np.inf  # let go in the air


def _up(z: float) -> np.ndarray:
    lift = np.zeros((4, 4))
    lift[2, 3] = z
    return lift


def test_a_carry_a_push_follows_is_judged_against_the_release():
    goal, release = pose_from_xyzrpy([1.0, 0, 0, 0, 0, 0]), pose_from_xyzrpy([0.93, 0, 0, 0, 0, 0])
    kinds = (
        "move",
        "approach",
        "grasp",
        "carry",
        "release",
        "retreat",
        "move",
        "approach",
        "push",
        "retreat",
    )
    motion = FakeMotion(tuple(FakeSegment(k) for k in kinds))
    monitor = Monitor({"a": np.eye(4)}, (0.01, np.radians(3.0)), {"a": release})
    assert monitor.check(1, FakeStep("a", goal), motion, 3, {"a": release}) == []  # let go short: planned
    events = monitor.check(1, FakeStep("a", goal), motion, 3, {"a": goal})
    assert [(e.kind, e.error_mm) for e in events] == [("dropped", 70.0)]
    assert monitor.check(1, FakeStep("a", goal), motion, 5, {"a": release}) == []  # still to be pushed
    assert [e.kind for e in monitor.check(1, FakeStep("a", goal), motion, 9, {"a": release})] == ["misplaced"]


def test_the_pusher_may_park_the_other_arm_home_first():
    @dataclass
    class _Planner:
        q: dict

    assert _parkings(_Planner({"left": home("left"), "right": home("right")}), "left") == [()]
    away = home("right") + 0.3
    assert _parkings(_Planner({"left": home("left"), "right": away}), "left") == [(), ("right",)]
