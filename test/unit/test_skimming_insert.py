"""A sideways insert that skims its support is set down beyond its thread and slides in
(object_planning/object_lines.py; issue 27, scale 1).

The FurnitureBench chair built on its front (test_build_orientation.py): each leg screws into
the seat along the table, its front face 1.5 mm above it, so backing it out along its thread
never clears the object planner's margin (`assemble` stopped there on every seed). The leg is
now set down from above at the first pose backed out along the thread where it touches nothing
(out of its thread) and can rise, and goes in along the axis from there."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS

from pr2_assembly.authoring.assembled_model import assembled_model, on_side
from pr2_assembly.authoring.furniture_bench import files_root, furniture_bench_source
from pr2_assembly.model import load_task
from pr2_assembly.object_planning import object_lines, scale
from pr2_assembly.object_planning.object_lines import StepError
from pr2_assembly.object_planning.part_probe import Scene, StepProbes
from pr2_assembly.task_planning.removal import removal_directions

SEAT, LEG = "chair_seat", "chair_leg1"
pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


def test_a_leg_screwed_in_along_the_table_is_set_down_out_of_its_thread(tmp_path):
    sources = [s for s in furniture_bench_source("chair") if s.name in (SEAT, LEG)]
    model = assembled_model(sources, load_task(WORLDS / "table"), SEAT, "auto", 1e-3)
    task = on_side(model, "side_+y", SEAT).goal_task(tmp_path / "chair")
    goals = {p.name: p.goal for p in task.parts}
    table_top = model.surface.z
    leg = task.part(LEG).mesh
    assert (leg.vertices @ goals[LEG][:3, :3].T + goals[LEG][:3, 3])[:, 2].min() - table_top == pytest.approx(
        0.0015, abs=2e-4
    )  # the leg's front 1.5 mm above the table
    approach = -removal_directions(task, 60.0, last=(SEAT,))[LEG]
    assert abs(approach[2]) < 1e-6  # along its thread, level with the table
    probes = StepProbes.build(Scene(task), goals, LEG, (0.005, 3e-4, 0.02))
    assert object_lines.threaded(probes)
    with pytest.raises(StepError, match="clears by the margin"):  # the straight way out skims
        object_lines.straight_out(probes, goals[LEG], -approach, probes.lengths.min_insert, "backing out")
    start = goals[LEG].copy()
    start[0, 3] -= 0.2  # lying on the table 20 cm aside
    lines = object_lines.plan_lines(probes, start, goals[LEG], np.array([0.0, 0.0, 1.0]), approach)
    slide = lines.target[:3, 3] - lines.hover[:3, 3]
    assert 0.0 < slide @ approach <= 0.05 and np.allclose(slide, (slide @ approach) * approach)
    assert probes.exact.free(lines.hover)  # wholly out of its thread where it is set down
    drop = lines.pre_insert[:3, 3] - lines.hover[:3, 3]
    assert drop[2] >= scale.MIN_INSERT_M - 1e-9 and np.allclose(drop[:2], 0.0)
    assert all(probes.contact.free(pose) for pose in lines.insert())
