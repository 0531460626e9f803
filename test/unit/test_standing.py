"""The partial assembly stands at each step of its build (issue 27, scale 1; task_planning/standing.py).

On the real FurnitureBench chair as make_task places it (the back, a 3 cm plate on its edge, as
the base): the back alone stands, the back with the seat fastened topples (their centre of mass
3.2 mm beyond the strip the back touches the table along), so task planning finds no order that
way up (make_task builds it on its front instead: test_build_orientation.py). The stool and the
square table stand at every step of their builds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import assembled_model, ordered_model
from pr2_assembly.authoring.assembly_placement import assembled_goals
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.authoring.order_check import NoOrderError, order_task
from pr2_assembly.authoring.thread_fit import screw_connections
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode
from pr2_assembly.task_planning import plan
from pr2_assembly.task_planning.disassembly import AssemblyModel
from pr2_assembly.task_planning.removal_order import disassemble
from pr2_assembly.task_planning.standing import ground_points, outside_by, topple_reason
from pr2_assembly.task_planning.task_planner import heuristic_order

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
SEAT, BACK = "chair_seat", "chair_back"


def _goal_task(tmp_path, model_name: str, names=None):
    """``model_name``'s parts (``names``, default all) at their goals as make_task places them
    first on worlds/table (its base and way up), as make_task's order check sees them."""
    sources = [s for s in furniture_bench_source(model_name) if names is None or s.name in names]
    m = assembled_model(sources, load_task(WORLDS / "table"), None, "auto", 1e-3)
    goals = assembled_goals(m.sources, m.turn, m.surface, (m.surface.lower + m.surface.upper) / 2)
    screws = screw_connections(m.contacts)
    return order_task(m.scene, m.parts, goals, {}, m.kept, tmp_path, m.tolerance, m.overlaps, screws)


def test_the_contact_points_are_the_lowest_vertices_over_the_carrier_and_a_line_contact_counts():
    import trimesh

    plate = trimesh.creation.box((0.1, 0.03, 0.2))  # a plate on its edge, 3 cm thick
    pose = np.eye(4)
    pose[2, 3] = 0.1
    points = ground_points(plate, pose, np.array([[-1.0, -1.0, 1.0, 1.0]]))
    assert np.allclose(np.sort(np.unique(np.round(points[:, 1], 6))), [-0.015, 0.015])
    assert outside_by([0.0, 0.014], points) == 0.0
    assert outside_by([0.0, 0.0182], points) == pytest.approx(0.0032)
    assert ground_points(plate, pose, np.array([[0.2, 0.2, 0.3, 0.3]])).shape == (0, 2)  # not over it
    rod = np.array([[-0.05, 0.0], [0.05, 0.0]])  # a rod lying down touches along a line
    assert outside_by([0.01, 0.0005], rod) == pytest.approx(0.0005)
    assert outside_by([0.07, 0.0], rod) == pytest.approx(0.02)


@needs_files
def test_the_chairs_back_stands_alone_and_topples_with_its_seat_so_no_order_is_found(tmp_path):
    task = _goal_task(tmp_path, "chair", (BACK, SEAT))
    model = AssemblyModel(task).build()
    assert topple_reason(model, {BACK}) == ""  # one part: the per-part rule, and it is carried
    assert not model.unsupported([BACK, SEAT], {BACK, SEAT})  # each part alone is carried
    why = topple_reason(model, {BACK, SEAT})
    assert f"{BACK}, {SEAT} topple together" in why and "work_table" in why
    beyond = float(why.split("lies ")[1].split(" mm")[0])
    assert beyond == pytest.approx(3.2, abs=0.3)  # measured in the simulator: 135 mm / 57 deg
    result = plan(task, time_budget_s=60.0)
    assert not result.success and result.error_code == ErrorCode.NO_ORDER
    assert "does not stand" in result.message and "topple together" in result.message


@needs_files
@pytest.mark.parametrize("model_name", ["stool", "square_table"])
def test_a_stool_and_a_square_table_stand_at_every_step_of_their_build(tmp_path, model_name):
    task = _goal_task(tmp_path, model_name)
    model = AssemblyModel(task).build()
    order, _ = heuristic_order(model)
    result = disassemble(model, order)
    assert result.success
    build = [name for name, _ in reversed(result.removals)]
    for k in range(1, len(build) + 1):
        assert topple_reason(model, build[:k]) == "", build[:k]


def test_make_task_builds_a_model_the_other_way_up_when_its_first_way_topples(tmp_path):
    import trimesh

    from pr2_assembly.authoring.assembled_source import read_source

    source = Path(tmp_path) / "assembled"
    source.mkdir()
    plate = trimesh.creation.box((0.10, 0.01, 0.10)).apply_translation((0, 0, 0.05))  # on its edge
    arm = trimesh.creation.box((0.08, 0.08, 0.02)).apply_translation((0, 0.045, 0.09))  # at its top
    plate.export(source / "plate.stl")
    arm.export(source / "arm.stl")
    sources = read_source(source)
    model = assembled_model(sources, load_task(WORLDS / "table"), "plate", "auto", 1e-3)
    assert not model.flip  # the plate is at the bottom upright: the first choice
    with pytest.raises(NoOrderError, match="plate topple together"):
        ordered_model(model, "no", Path(tmp_path) / "task")  # asked upright: no other way
    turned = ordered_model(model, "auto", Path(tmp_path) / "task")
    assert turned.flip and turned.base == "plate"  # upside down the arm stands on the table too
