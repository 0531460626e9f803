"""make_task never writes a task that task planning rejects: every world and every FurnitureBench
import orders, and a model without an order is a one-line error and no folder."""

from __future__ import annotations

import re

import numpy as np
import pytest
import trimesh
from conftest import WORLD_NAMES, WORLDS
from fb_models import fb_on_table

from pr2_assembly.authoring import make_task
from pr2_assembly.authoring import progress as progress_module
from pr2_assembly.authoring.furniture_bench import MODELS, files_root
from pr2_assembly.authoring.order_check import NoOrderError, check_order
from pr2_assembly.authoring.progress import TimeLimitError
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import ErrorCode

FETCHED = (files_root() / "furniture_bench" / "config.py").is_file()
# upright on its back (a plate on its edge) the back and seat tip over; make_task builds it on its
# front (test_build_orientation.py)
TOPPLING = {"chair"}


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_every_world_passes_the_order_check(name):
    check_order(load_task(WORLDS / name))


@pytest.mark.skipif(not FETCHED, reason="FurnitureBench files not fetched (make setup)")
@pytest.mark.parametrize("model", MODELS)
def test_every_furniture_bench_import_orders_at_its_goal(model, tmp_path):
    assembled = fb_on_table(model)
    # a generous budget: this asks whether an order exists, not how fast (the cabinet's 5 s of
    # CPU overran the 30 s default on a loaded machine); speed is bench furniture-bench's
    budget = 300.0
    if model in TOPPLING:  # its partial assembly topples (test_standing.py): one line, no order
        with pytest.raises(NoOrderError, match="topple together"):
            check_order(assembled.goal_task(tmp_path / model), budget)
        return
    check_order(assembled.goal_task(tmp_path / model), budget)


def _caged_cube(folder):
    """A closed box of six walls with a cube resting on its floor inside: no way out."""
    folder.mkdir()
    walls = []
    for axis in range(3):  # six separate boards meeting at their edges (a flat-pack box)
        for side in (-1, 1):
            extents = np.array([0.2 - 0.02 * (k > axis) for k in range(3)])
            extents[axis] = 0.01
            centre = np.zeros(3)
            centre[axis] = side * 0.095
            walls.append(trimesh.creation.box(extents).apply_translation(centre))
    trimesh.util.concatenate(walls).export(folder / "cage.stl")
    trimesh.creation.box((0.05, 0.05, 0.05)).apply_translation((0, 0, -0.065)).export(folder / "cube.stl")
    return folder


def test_a_model_without_an_order_is_a_one_line_error_and_no_folder(tmp_path):
    out = tmp_path / "task"
    with pytest.raises(NoOrderError) as error:
        make_task(_caged_cube(tmp_path / "assembled"), out)
    message = str(error.value)
    assert "\n" not in message
    assert re.search(r"(cube and cage|cage and cube): along \+z", message)  # the pair, the direction
    assert "deepens from 0.00 to " in message and " mm after " in message  # the measured depth
    ways = ["upside down", "on its -y side", "on its +y side", "on its +x side", "on its -x side"]
    assert [w for w in ways if f"; {w}: " in message] == ways  # every build orientation's reason
    assert message.startswith("no assembly order for task: ") and message.count("no assembly order") == 1
    assert not out.exists()


def test_no_order_error_keeps_the_task_and_the_reason_it_names():
    error = NoOrderError.of_task("chair", "the seat  cannot go in")
    assert str(error) == "no assembly order for chair: the seat cannot go in"
    assert (error.task_name, error.reason) == ("chair", "the seat cannot go in")
    assert NoOrderError("two ways failed").task_name == ""  # a message of its own names no task


def _logged_stages(caplog) -> list[str]:
    """The stage of each progress line ``[  5.1 s] STAGE (3.2 work s)``."""
    lines = [r.getMessage() for r in caplog.records if "] " in r.getMessage()]
    return [re.sub(r" \([\d.]+ work s\)$", "", line.split("] ", 1)[1]) for line in lines]


def test_progress_names_each_stage_and_the_time_limit_names_the_one_it_stopped_in(tmp_path, caplog):
    source = _caged_cube(tmp_path / "assembled")
    with caplog.at_level("INFO", logger="pr2_assembly.make_task"), pytest.raises(NoOrderError):
        make_task(source, tmp_path / "task")
    stages = _logged_stages(caplog)
    assert stages[:3] == ["reading the model", "measuring contacts", "task planning the goal assembly"]
    with pytest.raises(TimeLimitError, match=r"time limit of 0 s reached while reading the model") as error:
        make_task(source, tmp_path / "task", time_limit_s=0.0)
    assert error.value.code == ErrorCode.TIMEOUT and not (tmp_path / "task").exists()


def test_each_build_orientation_tried_is_named_in_a_progress_line(tmp_path, caplog, monkeypatch):
    monkeypatch.setattr(progress_module, "HEARTBEAT_S", 0.0)  # every tick writes its line
    with caplog.at_level("INFO", logger="pr2_assembly.make_task"), pytest.raises(NoOrderError):
        make_task(_caged_cube(tmp_path / "assembled"), tmp_path / "task")
    lines = set(_logged_stages(caplog))
    names = ["upright", "upside down", "side_-y", "side_+y", "side_+x", "side_-x"]
    for k, name in enumerate(names, 1):
        assert f"task planning the goal assembly: build orientation {k}/6: {name}" in lines
