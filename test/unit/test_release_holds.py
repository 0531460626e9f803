"""A part let go short of its goal is held by any grasp that holds it (issue 27: the drawer).

The ten grasps ranked best at a goal lie nearest the part's centre of mass: for the real
FurnitureBench drawer's top container (worlds/table, make_task's first placement at yaw 0) they
work only 4 cm or more short of its goal, where its centre of mass is past the box's front edge.
Every proposal that holds it is tried at a release as well, and one on its front panel lets it
go where it rests on the box. Skipped without the FurnitureBench files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fb_models import fb_on_table
from test_furniture_bench import pytestmark as _fetched  # noqa: F401  (the same skip rule)

from pr2_assembly.authoring.furniture_bench import files_root

TOP = "drawer_container_top"


def drawer_at_first_placement(name: str):
    """The drawer at make_task's first placement at yaw 0 (it opens along +y): (its assembled
    model, the goals, the top container's insertion, obstruction and support bodies there, the
    reach model); ``name`` names its goal task's folder."""
    from pr2_assembly.authoring.assembly_placement import (
        DEFAULT_TOLERANCE_M,
        _assembly_positions,
        assembled_goals,
        goal_bodies,
        goal_obstruction,
    )
    from pr2_assembly.authoring.task_making import _reach_model
    from pr2_assembly.model import load_task, resolve_task_folder
    from pr2_assembly.task_planning import removal_directions

    if not (files_root() / "furniture_bench" / "config.py").is_file():
        pytest.skip("FurnitureBench files not fetched (make setup)")
    scene = load_task(resolve_task_folder("worlds/table"))
    model = fb_on_table("drawer")
    insertion = -removal_directions(model.goal_task(Path("/tmp") / name))[TOP]
    reach = _reach_model(scene, model.surface)
    xy = next(iter(_assembly_positions(model.sources, model.turn, model.surface, (0.6, 0.0))))
    goals = assembled_goals(model.sources, model.turn, model.surface, xy)
    obstruction = goal_obstruction(model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M)
    bodies = goal_bodies(model.kept, model.parts, goals, TOP, DEFAULT_TOLERANCE_M)
    return model, goals, insertion, obstruction, bodies, reach


@pytest.fixture(scope="module")
def drawer():
    """The top container there: (part, goal, insertion, obstruction, bodies, reach)."""
    model, goals, insertion, obstruction, bodies, reach = drawer_at_first_placement("drawer_yaw0")
    return model.parts[TOP], goals[TOP], insertion, obstruction, bodies, reach


def test_the_top_container_is_let_go_where_it_rests_by_a_grasp_past_the_ten_best(drawer):
    from pr2_assembly.authoring.grasp_holds import MAX_GRASPS, holds_at
    from pr2_assembly.authoring.push_release import _releases, find_push, release_holds
    from pr2_assembly.authoring.release_support import MAX_TILT_RAD, release_tilt

    part, goal, insertion, obstruction, bodies, reach = drawer
    np.testing.assert_allclose(insertion, (0.0, -1.0, 0.0), atol=1e-9)  # into the box
    best = holds_at(part, goal, reach.torso_inv)
    assert len(best) == 2 * MAX_GRASPS  # the ten best, either arm
    every = release_holds(part, goal, best)
    assert every[: len(best)] == best and len(every) > len(best)  # the usual ones first
    choice = find_push(reach, part, goal, insertion, best, obstruction, None, bodies)
    assert choice is not None and choice.push.distance_m <= 0.02 + 1e-9
    release = choice.push.release(goal)
    assert release_tilt(part.mesh, release, bodies) <= MAX_TILT_RAD  # it rests on the box
    assert choice.hold not in best  # a grasp the ten best do not have ...
    assert not any(_releases(reach, h, release, obstruction, None) for h in best)  # ... nor need
    # the best-ranked grasps first work 4 cm out, where the container tips over the box's edge
    far = goal.copy()
    far[:3, 3] -= 0.04 * insertion
    assert any(_releases(reach, h, far, obstruction, None) for h in best)
    assert release_tilt(part.mesh, far, bodies) > MAX_TILT_RAD
