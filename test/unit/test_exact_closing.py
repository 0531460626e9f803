"""Fingers close on a part's exact surface, not on the fitted pieces standing outside it.

bench furniture-bench, lamp seed 4: the simulator's fingers stopped on the fitted slabs of the
lamp hood, which stand up to 1 cm outside its 4 mm cone on each side, so the hand closed wider than
the grasp the planner measured; the release (that width plus 2 cm) was then taken for a squeeze
and the hand carried the placed hood away. :func:`sim_grasp.exact_patch` measures the closing
gap on the triangles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import ode
import pytest
import trimesh

from pr2_assembly.model import load_task
from pr2_assembly.simulation.sim_grasp import exact_patch, probe
from pr2_assembly.simulation.simulation import Simulation

WORLDS = Path(__file__).resolve().parents[2] / "worlds"
RING_OUTER_M = 0.03


@pytest.fixture(scope="module")
def arm():
    sim = Simulation(load_task(WORLDS / "table"))
    arm = sim.robot.arms["left"]
    arm.set_gap(0.085)
    return arm


def _ring_across_the_pads(arm) -> trimesh.Trimesh:
    """A thin ring (3 cm outer radius, 2 mm wall) standing between the pads, its axis tool z."""
    ring = trimesh.creation.annulus(r_min=RING_OUTER_M - 0.002, r_max=RING_OUTER_M, height=0.03)
    return ring.apply_transform(arm.tool_pose())


def test_the_fingers_close_on_the_ring_not_on_a_box_round_it(arm):
    ring = _ring_across_the_pads(arm)
    patch = exact_patch(arm, np.asarray(ring.triangles), arm.gap)
    assert patch is not None and patch.closed_gap == pytest.approx(2.0 * RING_OUTER_M, abs=1e-3)
    box = ode.GeomBox(None, (0.08, 0.08, 0.03))  # a fitted piece 1 cm outside the ring on each side
    box.setPosition(tuple(arm.tool_pose()[:3, 3]))
    box.setRotation(tuple(arm.tool_pose()[:3, :3].ravel()))
    _name, on_the_box = probe(arm, {"ring": [box]}, arm.gap)
    assert on_the_box.closed_gap == pytest.approx(0.08, abs=1e-3)


def test_no_patch_when_nothing_lies_between_the_pads(arm):
    far = trimesh.creation.box((0.01, 0.01, 0.01)).apply_translation(arm.tool_pose()[:3, 3] + [0, 0, 0.5])
    assert exact_patch(arm, np.asarray(far.triangles), arm.gap) is None
