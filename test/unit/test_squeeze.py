"""The two-handed squeeze on a real part: FurnitureBench's square-table leg at life size (scale 4),
12 cm square, wider than the PR2's 8.8 cm jaws everywhere but at its thread. The squeeze presses
two opposite faces with the closed fingertips, along a line through (or beside) the centre of
mass; the leg's sides carry a 10 x 10 cm, 5 mm deep label pocket where that line meets them."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pr2_assembly.arm_planning.squeeze import (
    JAW_MAX_M,
    PAD_MARGIN_M,
    effort_limits,
    joint_torques,
    pressed,
    squeeze_force_n,
    squeeze_proposals,
)
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model.solids import solid_centre_of_mass, solid_volume
from pr2_assembly.model.task import DEFAULT_DENSITY
from pr2_assembly.robot.kinematics import ArmKinematics
from pr2_assembly.robot.squeeze_pads import fingertip_front

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
LEG = "square_table_leg1"


def _leg(scale: float) -> trimesh.Trimesh:
    return next(s for s in furniture_bench_source("square_table", scale) if s.name == LEG).mesh


@pytest.fixture(scope="module")
def leg() -> trimesh.Trimesh:
    return _leg(4.0)


@pytest.fixture(scope="module")
def squeezes(leg):
    return squeeze_proposals(leg)


def _pad_points(tool: np.ndarray) -> np.ndarray:
    """The closed fingertip front's centre and corners (5, 3) for a tool pose, part frame."""
    front, half_y, half_z = fingertip_front()
    local = [(front, 0.0, 0.0)] + [(front, sy * half_y, sz * half_z) for sy in (-1, 1) for sz in (-1, 1)]
    return np.asarray(local) @ tool[:3, :3].T + tool[:3, 3]


def test_the_leg_is_squeezed_across_its_12_cm_sides_and_end_to_end(squeezes):
    widths = sorted({round(s.width, 3) for s in squeezes})
    assert widths == [0.12, 0.35]  # two pairs of sides, and the ends (thread tip to top end)
    assert all(s.width > JAW_MAX_M for s in squeezes)
    sides = [s for s in squeezes if round(s.width, 3) == 0.12]
    axes = {tuple(np.round(np.abs(s.normals[0]), 3)) for s in sides}
    assert len(axes) == 2  # both pairs of opposite sides


def test_the_closed_fingertips_press_opposite_faces_on_the_real_surface(leg, squeezes):
    for squeeze in squeezes:
        a, b = (g.tool_in_part for g in squeeze.grasps)
        assert a[:3, 0] @ b[:3, 0] < -0.999  # the grippers face each other
        for grasp, normal in zip(squeeze.grasps, squeeze.normals):
            assert grasp.width == 0.0  # closed
            assert grasp.tool_in_part[:3, 0] @ normal < -0.999  # approach along the inward normal
            _closest, distance, _tri = trimesh.proximity.closest_point(leg, _pad_points(grasp.tool_in_part))
            assert distance.max() < 1e-3  # the whole fingertip front on the exact face


def test_the_squeeze_line_runs_through_the_centre_of_mass_or_beside_the_label_pocket(leg, squeezes):
    com = solid_centre_of_mass(leg)
    for squeeze in squeezes:
        axis = squeeze.points[1] - squeeze.points[0]
        axis /= np.linalg.norm(axis)
        beside = (squeeze.points[0] - com) - ((squeeze.points[0] - com) @ axis) * axis
        np.testing.assert_allclose(beside, squeeze.offset, atol=1e-6)  # one offset for both faces
        assert abs(squeeze.offset @ axis) < 1e-9
    ends = [s for s in squeezes if round(s.width, 3) == 0.35]
    assert all(np.linalg.norm(s.offset) < 1e-9 for s in ends)  # the ends are whole at the line
    sides = [s for s in squeezes if round(s.width, 3) == 0.12]
    # the centre of mass's line meets the pocket (its edge 2 cm from the line): moved out of it
    # by the pocket's edge, the fingertip front's half height and the margin
    assert min(np.linalg.norm(s.offset) for s in sides) >= 0.02 + 0.01 + PAD_MARGIN_M - 1e-6


def test_the_pocket_itself_is_not_offered(leg, squeezes):
    """A line through the centre of mass would press into the 5 mm pocket: rejected."""
    for squeeze in squeezes:
        for grasp in squeeze.grasps:
            pad = _pad_points(grasp.tool_in_part)
            assert trimesh.proximity.closest_point(leg, pad)[1].max() < 1e-3


def test_at_the_kits_size_the_leg_fits_the_jaws_and_gets_no_squeeze():
    assert squeeze_proposals(_leg(1.0)) == ()  # 3 cm sides, 8.75 cm long: a pinch grasp's part


def test_pressing_moves_the_tool_into_the_face(squeezes):
    grasp = squeezes[0].grasps[0]
    deeper = pressed(grasp, 0.004)
    step = deeper.tool_in_part[:3, 3] - grasp.tool_in_part[:3, 3]
    np.testing.assert_allclose(step, 0.004 * grasp.tool_in_part[:3, 0], atol=1e-12)


def test_the_force_that_carries_the_leg_is_inside_the_arm_efforts(leg):
    mass = DEFAULT_DENSITY * solid_volume(leg)
    force = squeeze_force_n(mass, 0.7)
    assert force == pytest.approx(2.0 * mass * 9.81 / 1.4)
    kin = ArmKinematics("right")
    q = kin.ik(np.array([[0, 1, 0, 0.6], [-1, 0, 0, -0.06], [0, 0, 1, -0.2], [0, 0, 0, 1.0]]), kin.mid).q
    inward = kin.fk(q)[:3, 0]  # pressing along the approach, plus half the weight
    torques = joint_torques(kin, q, force * inward + np.array([0.0, 0.0, -mass * 9.81 / 2]))
    assert np.all(np.abs(torques) < effort_limits(kin))
    press = joint_torques(kin, q, force * inward)
    assert np.all(np.abs(press[4:]) < 1e-3)  # the press passes through the wrist centre
