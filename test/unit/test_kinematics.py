"""PR2 arm FK/IK: round trips, continuity along paths, failures as return values."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import NEAR_SINGULAR_Q, NEAR_SINGULAR_STEP

from pr2_assembly.model.errors import AssemblyError, ErrorCode
from pr2_assembly.robot.kinematic_tree import axis_rotation
from pr2_assembly.robot.kinematics import ArmKinematics

SIDES = ("right", "left")


@pytest.fixture(scope="module", params=SIDES)
def arm(request):
    return ArmKinematics(request.param)


def _random_q(arm, rng, n):
    lower = np.where(arm.continuous, -np.pi, arm.lower)
    upper = np.where(arm.continuous, np.pi, arm.upper)
    return rng.uniform(lower, upper, size=(n, 7))


def _rotate_about_tool_x(pose, angle):
    out = pose.copy()
    out[:3, :3] = pose[:3, :3] @ axis_rotation((1.0, 0.0, 0.0), angle)
    return out


def test_fk_at_zero_points_along_x(arm):
    pose = arm.fk(np.zeros(7))
    y = -0.188 if arm.side == "right" else 0.188
    assert pose[:3, 3] == pytest.approx([1.001, y, 0.0])
    assert pose[:3, :3] == pytest.approx(np.eye(3))


def test_link_poses_cover_the_arm_and_match_fk(arm):
    q = arm.mid
    closed, opened = arm.link_poses(q, 0.0), arm.link_poses(q, 0.08)
    p = arm.joint_names[0][0]
    for link in ("shoulder_pan_link", "upper_arm_link", "forearm_link", "gripper_palm_link",
                 "gripper_l_finger_tip_link", "gripper_r_finger_tip_link"):  # fmt: skip
        assert f"{p}_{link}" in closed
    assert closed[arm.tool_link] == pytest.approx(arm.fk(q))

    def tip_gap(poses):
        tips = [poses[f"{p}_gripper_{s}_finger_tip_link"][:3, 3] for s in "lr"]
        return np.linalg.norm(tips[0] - tips[1])

    assert tip_gap(opened) - tip_gap(closed) == pytest.approx(0.08, abs=2e-3)


def test_compiled_link_poses_agree_with_the_joint_by_joint_product(arm):
    """fk_kernel.tree_poses against the URDF tree multiplied out joint by joint in numpy."""
    tree = arm._tree
    rng = np.random.default_rng(3)
    for q in _random_q(arm, rng, 50):
        gap = float(rng.uniform(0.0, 0.09))
        values = dict(zip(arm.joint_names, q))
        values.update(tree.finger_values(gap))
        expected = {tree.root: np.eye(4)}
        for joint in tree.joints:
            value = values.get(joint.name, 0.0)
            if joint.mimic is not None:
                value = joint.mimic[1] * values.get(joint.mimic[0], 0.0) + joint.mimic[2]
            expected[joint.child] = expected[joint.parent] @ joint.origin @ joint.motion(value)
        got = arm.link_poses(q, gap)
        assert set(got) == set(expected) - {tree.root}
        for link, pose in got.items():
            np.testing.assert_allclose(pose, expected[link], atol=1e-12)


def test_round_trip_200_random_poses(arm):
    rng = np.random.default_rng(7)
    for q in _random_q(arm, rng, 200):
        target = arm.fk(q)
        result = arm.ik(target)
        assert result.success, result.message
        assert result.position_error_m <= 1e-5 and result.orientation_error_rad <= 1e-4
        assert arm.within_limits(result.q)
        position, rotation = arm.pose_error(result.q, target)
        assert position <= 1e-5 and rotation <= 1e-4


def test_seeded_with_the_answer_returns_it(arm):
    rng = np.random.default_rng(3)
    for q in _random_q(arm, rng, 20):
        result = arm.ik(arm.fk(q), q)
        assert result.success and result.q == pytest.approx(q, abs=1e-6)


@pytest.mark.parametrize("joint", [4, 6])
def test_no_jump_through_pi(arm, joint):
    """Paper failure mode 'IK jumped between -pi and pi': sweep a roll joint through +-pi."""
    q = arm.mid.copy()
    q[joint] = 2.6
    seed, steps = q.copy(), []
    for value in np.arange(2.6, 3.8, 0.02):  # crosses pi
        q[joint] = value
        result = arm.ik(arm.fk(q), seed)
        assert result.success, result.message
        steps.append(np.max(np.abs(result.q - seed)))
        seed = result.q
    assert max(steps) <= 0.2
    assert seed[joint] == pytest.approx(q[joint], abs=1e-6)  # unwrapped past pi


def test_wrist_roll_target_sweep_through_pi(arm):
    """The target itself turns about the tool axis through +-pi: no step > 0.2 rad."""
    q = arm.mid.copy()
    q[6] = 2.6
    base, seed, steps = arm.fk(q), q.copy(), []
    for angle in np.arange(0.0, 1.2, 0.02):
        result = arm.ik(_rotate_about_tool_x(base, angle), seed)
        assert result.success, result.message
        steps.append(np.max(np.abs(result.q - seed)))
        seed = result.q
    assert max(steps) <= 0.2 and seed[6] > np.pi


def test_no_missing_waypoints_along_a_straight_line(arm):
    """Paper failure mode 'no IK at some waypoints': every point of a line is solved."""
    y = -1.0 if arm.side == "right" else 1.0
    start, goal = np.eye(4), np.eye(4)
    start[:3, 3] = [0.55, y * 0.45, -0.25]
    goal[:3, 3] = [0.75, y * 0.05, 0.15]
    seed = arm.ik(start).q
    for s in np.linspace(0.0, 1.0, 101):
        target = start.copy()
        target[:3, 3] = (1 - s) * start[:3, 3] + s * goal[:3, 3]
        result = arm.ik(target, seed, max_joint_step=0.2)
        assert result.success, (s, result.message)
        seed = result.q


def test_unreachable_pose_fails_with_a_message(arm):
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.0]
    result = arm.ik(target)
    assert not result.success and result.q is None
    assert "out of reach" in result.message and result.error_code == ErrorCode.UNREACHABLE


def test_pose_outside_limits_fails():
    arm = ArmKinematics("right")
    target = np.eye(4)
    target[:3, 3] = [0.0, 0.6, 0.0]  # behind the left shoulder: pan cannot turn there
    result = arm.ik(target)
    assert not result.success and "soft joint limits" in result.message


def test_max_joint_step_reports_limit_violation(arm):
    q = arm.mid.copy()
    q[0] += 0.8 if arm.side == "left" else -0.8
    result = arm.ik(arm.fk(q), arm.mid, max_joint_step=0.05)
    assert not result.success and result.error_code == ErrorCode.LIMIT_VIOLATION


def test_deterministic(arm):
    target = arm.fk(_random_q(arm, np.random.default_rng(11), 1)[0])
    first, second = arm.ik(target), ArmKinematics(arm.side).ik(target)
    assert np.array_equal(first.q, second.q)


def test_ik_all_returns_verified_solutions_in_limits(arm):
    q = _random_q(arm, np.random.default_rng(5), 1)[0]
    target = arm.fk(q)
    solutions = arm.ik_all(target)
    assert len(solutions) > 10
    for solution in solutions:
        assert arm.within_limits(solution)
        assert arm.pose_error(solution, target)[0] <= 1e-5


def test_bad_input_raises(arm):
    with pytest.raises(AssemblyError):
        arm.fk(np.zeros(6))
    with pytest.raises(AssemblyError):
        arm.ik(np.eye(3))
    with pytest.raises(AssemblyError):
        arm.ik(np.eye(4), np.zeros(6))
    with pytest.raises(AssemblyError, match="finite"):
        arm.ik(np.full((4, 4), np.nan))
    with pytest.raises(AssemblyError, match="finite"):
        arm.ik(arm.fk(arm.mid), np.full(7, np.inf))
    with pytest.raises(AssemblyError, match="weights"):
        arm.ik(arm.fk(arm.mid), weights=np.ones(3))


def test_kdl_chain_fk_agrees():
    pytest.importorskip("PyKDL")
    import PyKDL

    from pr2_assembly.bench.ik_baselines import KdlSolver, jnt_array

    arm = ArmKinematics("right")
    kdl, frame = KdlSolver(arm), PyKDL.Frame()
    for q in _random_q(arm, np.random.default_rng(2), 5):
        kdl.fk.JntToCart(jnt_array(q), frame)
        position = np.array([frame.p[i] for i in range(3)])
        assert position == pytest.approx(arm.fk(q)[:3, 3], abs=1e-12)


def test_refined_step_crosses_a_near_singular_wrist_continuously():
    from pr2_assembly.model.geometry import interpolate
    from pr2_assembly.robot.kinematics import REFINE_PARTS, ik_refined

    arm = ArmKinematics("right")
    start = arm.fk(NEAR_SINGULAR_Q)
    goal = start.copy()
    goal[:3, 3] += NEAR_SINGULAR_STEP
    direct = arm.ik(goal, NEAR_SINGULAR_Q, max_joint_step=0.25)
    assert not direct.success and direct.error_code == ErrorCode.LIMIT_VIOLATION
    path = ik_refined(arm, start, goal, NEAR_SINGULAR_Q, 0.25)
    assert path is not None and path.shape == (REFINE_PARTS, 7)
    steps = np.abs(np.diff(np.vstack([NEAR_SINGULAR_Q, path]), axis=0))
    assert steps.max() <= 0.25
    wanted = interpolate(start, goal, np.arange(1, REFINE_PARTS + 1) / REFINE_PARTS)
    for q, pose in zip(path, wanted):
        position, rotation = arm.pose_error(q, pose)
        assert position < 1e-5 and rotation < 1e-4
    assert np.all(path >= arm.lower - 1e-9) and np.all(path <= arm.upper + 1e-9)


def test_refined_step_fails_when_a_part_still_needs_too_large_a_step(arm):
    from pr2_assembly.robot.kinematics import ik_refined

    q = arm.mid.copy()
    start = arm.fk(q)
    flipped = _rotate_about_tool_x(start, np.pi / 2)  # 0.16 rad of wrist roll per part
    assert ik_refined(arm, start, flipped, q, 0.05) is None


def test_compiled_chain_fk_agrees_with_the_urdf_tree(arm):
    from pr2_assembly.robot import ik_search

    for q in _random_q(arm, np.random.default_rng(12), 20):
        assert ik_search.chain_pose(*arm._fk_chain, q) == pytest.approx(arm.fk(q), abs=1e-12)


def test_closed_form_candidates_are_exact_and_contain_the_source(arm):
    """Every candidate of zero violation reaches the target inside the limits; solving at the
    pan of a known configuration returns that configuration (one of the two roll branches)."""
    from pr2_assembly.robot import ik_closed_form as cf

    for q in _random_q(arm, np.random.default_rng(13), 20):
        target = arm.fk(q)
        pans = np.append(np.linspace(arm.lower[0], arm.upper[0], 30), q[0])
        candidates, violation = cf.solve_for_pans(arm.geometry, target, pans, arm.lower, arm.upper)
        exact = cf.unwrap_to_seed(candidates[violation == 0.0], q, arm.continuous)
        for c in exact:
            assert arm.within_limits(c)
            assert arm.pose_error(c, target)[0] < 1e-9
        assert np.min(np.max(np.abs(exact - q), axis=1)) < 1e-9
        assert np.all(violation[candidates[:, 0] == q[0]].min() == 0.0)


def test_lazy_wrist_skipping_keeps_the_exact_candidates_and_every_violation_when_none_is_exact(arm):
    from pr2_assembly.robot import ik_closed_form as cf

    geo, pans = arm.geometry.packed(), np.linspace(arm.lower[0], arm.upper[0], 60)
    reachable = arm.fk(arm.mid)
    hard = np.eye(4)
    hard[:3, 3] = [0.0, 0.6 if arm.side == "right" else -0.6, 0.0]  # nothing exact anywhere
    for target in (reachable, hard):
        full = np.empty((120, 7)), np.empty(120)
        lazy = np.empty((120, 7)), np.empty(120)
        cf.solve_pans_into(geo, target, pans, arm.lower, arm.upper, *full, False)
        cf.solve_pans_into(geo, target, pans, arm.lower, arm.upper, *lazy, True)
        exact = full[1] == 0.0
        assert exact.any() == (target is reachable)
        assert np.array_equal(exact, lazy[1] == 0.0)
        assert np.array_equal(full[0][exact], lazy[0][exact])
        if target is hard:
            assert np.array_equal(full[1], lazy[1]) and not np.isnan(lazy[0]).any()
