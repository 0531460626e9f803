"""The carry of a part held low near the robot (issue 27, the FurnitureBench cabinet at scale 1).

The left door stands on its end on the table and is carried to its release 5 cm out on its
rod, lying flat, by its one grasp (slanted 45 deg down, the left arm). Lifted 12 cm before it
turns, the turn has no IK solution inside the soft joint limits (the shoulder lift at its
limit); 3 cm up the arm follows it (:data:`carry_sweep.LIFTS_M`). make_task follows the carry
as the planners do: continuously (no joint step over the planners' bound, on the path densified
as they densify it), from a start whose approach the arm follows.
"""

from __future__ import annotations

import numpy as np
import pytest
from cabinet_models import FETCHED_ONLY, ROD_OUT, cabinet_goals, cabinet_on_table
from scipy.spatial.transform import Rotation

from pr2_assembly.arm_planning import (
    DEFAULT_MAX_JOINT_STEP_RAD,
    approach_followed,
    continuous_track,
    densify_path,
    first_solutions,
    resolve,
)
from pr2_assembly.arm_planning.arm_types import JOINT_CHECK_STEP_RAD
from pr2_assembly.authoring import carry_sweep
from pr2_assembly.authoring.carry_sweep import LIFT_M, LOW_LIFT_M, arm_sweep, carry_poses
from pr2_assembly.model.geometry import pose_from_xyzrpy
from pr2_assembly.model.task import Grasp, Push

pytestmark = FETCHED_ONLY
DOOR = "cabinet_door_left"
# make_task's one grasp of the left door at this placement (the written task's g0): the tool
# 45 deg down across the door's 12.5 mm thickness near its upper end
GRASP = Grasp(
    "g0", "left", pose_from_xyzrpy([-0.012839729, -0.014393398, 0.005, -np.pi / 2, 0, 0.75 * np.pi]), 0.0125
)
# the task make_task wrote before the carry was followed continuously: the door standing on its
# end at x 0.40, y -0.14 m, its grasp g0, its goal (let go 5 cm out along the rod)
WRITTEN_PICK = pose_from_xyzrpy([0.402308514, -0.138700027, 0.698700016, -np.pi / 2, 0.0, np.pi])
WRITTEN_GRASP = Grasp(
    "g0", "left", pose_from_xyzrpy([-0.001573838, -0.021815542, 0.005, np.pi / 2, 0, 0.75 * np.pi]), 0.0125
)
WRITTEN_GOAL = pose_from_xyzrpy([0.425050014, -0.0249375, 0.651450016, np.pi, 0.0, np.pi / 2])


@pytest.fixture(scope="module")
def door():
    _, model, _, reach = cabinet_on_table()
    goal = cabinet_goals()[DOOR]
    release = Push(ROD_OUT, 0.05).release(goal)
    mesh = model.parts[DOOR].mesh
    pick = np.eye(4)  # standing on its end: the goal turned 90 deg about y, 0.6 m out, 0.3 m right
    pick[:3, :3] = Rotation.from_euler("y", np.pi / 2).as_matrix() @ goal[:3, :3]
    pick[:3, 3] = [0.60, -0.30, 0.0]
    pick[2, 3] = model.surface.z - (mesh.vertices @ pick[:3, :3].T)[:, 2].min()
    return reach, pick, release


def _dense(reach, grasp, pick, release, lift):
    """The carry's tool poses (torso) densified as the planners densify a path."""
    return reach.torso_inv @ densify_path(carry_poses(pick, release, lift))[0] @ grasp.tool_in_part


def _largest_step(track) -> float:
    return float(np.max(np.abs(np.diff(np.asarray(track), axis=0))))


@pytest.fixture(scope="module")
def blocked(door):
    """``(kin, low, starts, nearest, middle, allowed)``: the left arm, the low carry's tools
    densified, the starts whose approach is followed, the nearest continuous track from them,
    its middle waypoint and ``allowed(k, q)``, False within 0.15 rad of that track over the 7
    waypoints around the middle (a blocked branch)."""
    reach, pick, release = door
    kin = reach.kin["left"]
    low = _dense(reach, GRASP, pick, release, LOW_LIFT_M)
    starts = [q for q in first_solutions(kin, low[0]) if approach_followed(kin, low[0], q)]
    nearest = next(t for t in (continuous_track(kin, low, s) for s in starts) if t is not None)
    middle = len(low) // 2

    def allowed(k: int, q: np.ndarray) -> bool:
        return not (abs(k - middle) <= 3 and np.max(np.abs(q - nearest[k])) < 0.15)

    return kin, low, starts, nearest, middle, allowed


def test_lifted_12_cm_the_turn_has_no_ik_inside_the_soft_limits(door):
    reach, pick, release = door
    kin = reach.kin["left"]
    tools = [reach.torso_inv @ pose @ GRASP.tool_in_part for pose in carry_poses(pick, release, LIFT_M)]
    counts = [len(kin.ik_all(tool, pan_step=0.05)) for tool in tools]
    assert counts[0] > 0 and counts[-1] > 0  # pick and release are reached
    assert min(counts) == 0  # mid-turn, 12 cm up: no solution on any shoulder-pan branch


def test_the_low_carry_is_followed_continuously_within_the_soft_limits(door, monkeypatch):
    reach, pick, release = door
    kin = reach.kin["left"]
    low = _dense(reach, GRASP, pick, release, LOW_LIFT_M)
    starts = first_solutions(kin, low[0])
    tracks = [t for t in (continuous_track(kin, low, s) for s in starts) if t is not None]
    assert tracks and all(kin.within_limits(q) for q in tracks[0])
    assert arm_sweep(reach, "left", GRASP, pick, release) is not None
    monkeypatch.setattr(carry_sweep, "LIFTS_M", (LIFT_M,))  # the 12 cm carry alone: refused
    assert arm_sweep(reach, "left", GRASP, pick, release) is None


def test_the_written_place_carries_only_by_a_branch_jump_or_from_a_start_without_approach():
    """Where make_task laid the door before: the one start with an approach (elbow up) followed
    the 3 cm carry only by a 0.7 rad jump; the elbow-down starts follow it continuously, but 5 cm
    back along the approach their wrist flex leaves its range. The carry sweep now refuses the
    place; 14 cm further out and 6 cm to the right every start has both."""
    _, _, _, reach = cabinet_on_table()
    kin, release = reach.kin["left"], Push(ROD_OUT, 0.05).release(WRITTEN_GOAL)
    poses = carry_poses(WRITTEN_PICK, release, LOW_LIFT_M)
    tools = [reach.torso_inv @ p @ WRITTEN_GRASP.tool_in_part for p in poses]
    dense = _dense(reach, WRITTEN_GRASP, WRITTEN_PICK, release, LOW_LIFT_M)
    starts = first_solutions(kin, tools[0])
    approached = [approach_followed(kin, tools[0], q) for q in starts]
    assert any(approached) and not all(approached)
    for start, approach in zip(starts, approached):
        old = carry_sweep._track(kin, tools, start)  # make_task's follow before: unbounded
        new = continuous_track(kin, dense, start)
        if approach:
            assert old is not None and _largest_step(old) > 0.5 and new is None
        else:
            assert new is not None and start[1] > 1.0  # elbow down (shoulder lift)
    assert arm_sweep(reach, "left", WRITTEN_GRASP, WRITTEN_PICK, release) is None
    further = WRITTEN_PICK.copy()
    further[:2, 3] = [0.54, -0.20]
    assert arm_sweep(reach, "left", WRITTEN_GRASP, further, release) is not None


def test_the_free_joint_is_resolved_around_a_blocked_branch(blocked):
    """With the nearest-solution track's configurations forbidden over 7 waypoints of the turn,
    the resolution finds another pan along the whole carry: continuous, exact, never forbidden."""
    kin, low, starts, nearest, middle, allowed = blocked

    def free(k: int, q: np.ndarray, _parent=None) -> bool:
        return allowed(k, q)

    found = resolve(kin, low, starts, DEFAULT_MAX_JOINT_STEP_RAD, free)
    track = found.q["left"]
    assert found.success and len(track) == len(low)
    assert _largest_step(track) <= DEFAULT_MAX_JOINT_STEP_RAD  # continuous: no 2 pi unwrap jump
    assert all(free(k, q) and kin.within_limits(q) for k, q in enumerate(track))
    assert max(float(np.abs(kin.fk(q) - tool).max()) for q, tool in zip(track, low)) < 1e-6
    assert np.max(np.abs(track[middle] - nearest[middle])) >= 0.15
    refused = resolve(kin, low, starts, DEFAULT_MAX_JOINT_STEP_RAD, free, finish=lambda q: False)
    assert not refused.success and refused.fail_index == len(low) - 1


def test_the_resolution_is_the_same_twice_and_its_chords_are_clear(blocked):
    """Resolved twice from the same starts (a free check that forbids the nearest track's middle
    and checks each chord as the arm planner does), the track is the same; each chord between
    kept solutions is within the step bound and clear at every interpolated configuration."""
    kin, low, starts, _, _, allowed = blocked

    def chord(q: np.ndarray, parent: np.ndarray) -> list:
        parts = int(np.ceil(np.max(np.abs(q - parent)) / JOINT_CHECK_STEP_RAD - 1e-9))
        return [parent + (q - parent) * (i / parts) for i in range(1, parts + 1)]

    def free(k: int, q: np.ndarray, parent: np.ndarray) -> bool:
        return all(allowed(k, c) for c in chord(q, parent))

    first, second = (resolve(kin, low, starts, DEFAULT_MAX_JOINT_STEP_RAD, free) for _ in range(2))
    assert first.success and np.array_equal(first.q["left"], second.q["left"])
    track = first.q["left"]
    assert np.max(np.abs(np.diff(track, axis=0))) <= DEFAULT_MAX_JOINT_STEP_RAD
    assert all(allowed(k, c) for k in range(1, len(track)) for c in chord(track[k], track[k - 1]))
