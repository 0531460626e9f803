"""Squeeze holds across every side of a life-size leg: the best squeeze of each axis is tried
before a second on any axis, and a squeeze along the vertical (which no upright torso's hands
press from the right and left) is not offered. On the real FurnitureBench desk at scale 4 on
worlds/island_table, leg 3 (at a corner near the long edge) is reached only by a squeeze
along the world y, which the first six holds left out before."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.arm_planning import squeeze_proposals
from pr2_assembly.authoring import task_making
from pr2_assembly.authoring.assembled_model import _as_part, work_surface
from pr2_assembly.authoring.assembly_placement import (
    _assembly_positions,
    assembled_goals,
    goal_obstruction,
)
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.grasp_reach import SQUEEZE_ACROSS_COS
from pr2_assembly.authoring.squeeze_holds import OFFSET_BAND_M, squeeze_holds
from pr2_assembly.authoring.task_layout import rotation
from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.model.ordering import banded

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
LEG3 = "desk_leg3"


@pytest.fixture(scope="module")
def desk_at_yaw_90():
    """The life-size desk's parts and goals at the first placement of yaw 90 deg on the island
    table (upright: its top is the base at the bottom), the scene's reach and obstacles."""
    sources = furniture_bench_source("desk", 4.0)
    scene = load_task(resolve_task_folder("worlds/island_table"))
    surface, kept = work_surface(scene)
    turned = rotation("z", np.pi / 2)
    middle = (surface.lower + surface.upper) / 2
    xy = _assembly_positions(sources, turned, surface, middle)[0]
    goals = assembled_goals(sources, turned, surface, xy)
    parts = {s.name: _as_part(s) for s in sources}
    return parts, goals, kept, task_making._reach_model(scene, surface)


def _axes(holds, pose: np.ndarray) -> list[tuple]:
    """Each hold's squeeze axis in the world at ``pose``, either sign, rounded."""
    found = []
    for hold in holds:
        axis = pose[:3, :3] @ dict(hold.grasps)["right"].tool_in_part[:3, 0]
        found.append(tuple(np.round(np.abs(axis), 1)))
    return found


def test_every_level_axis_is_offered_and_no_vertical_one(desk_at_yaw_90):
    parts, goals, _kept, reach = desk_at_yaw_90
    for name in ("desk_leg1", LEG3):
        holds = squeeze_holds(parts[name], goals[name], None, reach.torso_inv)
        axes = _axes(holds, goals[name])
        assert (1.0, 0.0, 0.0) in axes and (0.0, 1.0, 0.0) in axes  # both sides of the leg
        assert all(np.hypot(a[0], a[1]) >= SQUEEZE_ACROSS_COS for a in axes)  # none end to end
    lying = goals[LEG3] @ rotation("x", np.pi / 2)  # on its side: the end-to-end squeeze is level
    spans = [_span(h) for h in squeeze_holds(parts[LEG3], lying, None, reach.torso_inv)]
    assert max(spans) > 0.5  # pressed end to end (the leg is 50 cm long)
    assert max(_span(h) for h in squeeze_holds(parts[LEG3], goals[LEG3], None, reach.torso_inv)) < 0.2


def _span(hold) -> float:
    """How far apart (m) the two hands' tool points are."""
    (_, right), (_, left) = hold.grasps
    return float(np.linalg.norm(right.tool_in_part[:3, 3] - left.tool_in_part[:3, 3]))


def test_the_corner_leg_near_the_long_edge_is_reached_across_its_x_faces(desk_at_yaw_90):
    parts, goals, kept, reach = desk_at_yaw_90
    leg = parts[LEG3]
    obstruction = goal_obstruction(kept, parts, goals, LEG3, 1e-3, named=True)
    holds = squeeze_holds(leg, goals[LEG3], None, reach.torso_inv)
    verdicts = [reach.verdict(h, goals[LEG3], obstruction, reach.torsos(goals[LEG3])) for h in holds]
    working = [h for h, v in zip(holds, verdicts) if v.works]
    assert working
    for hold in working:  # pressed along the world y, from a station at the near (-x) edge
        assert _axes([hold], goals[LEG3]) == [(0.0, 1.0, 0.0)]
    # the six holds tried before (the first three squeezes by offset, two hand assignments each)
    ranked = sorted(
        enumerate(squeeze_proposals(leg.mesh)),
        key=lambda item: (banded(float(np.linalg.norm(item[1].offset)), OFFSET_BAND_M), item[0]),
    )
    old_axes = {tuple(np.round(np.abs(goals[LEG3][:3, :3] @ s.normals[0]), 1)) for _k, s in ranked[:3]}
    assert (0.0, 1.0, 0.0) not in old_axes


def test_nearly_parallel_axes_rank_as_one_axis_whatever_their_sign():
    """(0.03, -1, 0) and (-0.02, -1, 0) lie 2.9 deg apart: one axis, so the x squeeze, further
    out, is tried before the second of them (rounded keys once gave them opposite signs)."""
    from types import SimpleNamespace

    from pr2_assembly.authoring.squeeze_holds import _ranked

    def squeeze(name, offset, normal):
        n = np.asarray(normal, dtype=float)
        return SimpleNamespace(name=name, offset=np.asarray(offset), normals=(n / np.linalg.norm(n), -n))

    squeezes = [
        squeeze("y_near", (0.0, 0.0, 0.0), (0.03, -1.0, 0.0)),
        squeeze("y_twin", (0.0, 0.0, 0.02), (-0.02, -1.0, 0.0)),
        squeeze("x_far", (0.0, 0.0, 0.05), (1.0, 0.0, 0.0)),
        squeeze("y_apart", (0.0, 0.0, 0.08), (0.12, -1.0, 0.0)),  # 5 deg off: an axis of its own
    ]
    ranked = [s.name for s in _ranked(squeezes, [np.eye(4)])]
    assert ranked == ["y_near", "x_far", "y_apart", "y_twin"]
