"""make_task's build orientations (authoring/assembled_model.py): upright or upside down as
before, then the model on each of its sides (issue 27, scale 1).

On the real FurnitureBench chair: upright (on the back's top edge) the back and seat topple
together, upside down (on its legs) the seat cannot go on before the legs, on its -y side it
lies on its nuts, on its +x and -x sides the whole chair topples; on its +y side (its front:
the seat's front edge and the legs' fronts) the seat is the base, but each order either rocks
over or stands on a knife edge (test_tip_margin.py), so it has no build orientation. A model
that orders upright still chooses upright, with no side tried."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import WORLDS
from fb_models import fb_on_table

from pr2_assembly.authoring.assembled_model import (
    SIDES,
    TURN_CHOICES,
    assembled_model,
    build_way,
    on_side,
    ordered_model,
)
from pr2_assembly.authoring.assembled_source import read_source
from pr2_assembly.authoring.furniture_bench import files_root
from pr2_assembly.authoring.order_check import NoOrderError
from pr2_assembly.model import load_task
from pr2_assembly.model.errors import AssemblyError

needs_files = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)
SEAT, BACK = "chair_seat", "chair_back"


def test_the_sides_are_exact_quarter_turns_that_put_the_named_face_down():
    assert list(SIDES) == ["side_-y", "side_+y", "side_+x", "side_-x"]  # the documented order
    for name, turn in SIDES.items():
        axis = "xyz".index(name[-1])
        face = np.zeros(3)
        face[axis] = 1.0 if name[-2] == "+" else -1.0
        assert np.array_equal(turn[:3, :3] @ face, [0.0, 0.0, -1.0])  # that face now points down
        assert set(np.unique(np.abs(turn))) <= {0.0, 1.0}  # exact: no float noise to sort on


def test_turn_and_upside_down_are_one_choice_and_disagreeing_is_an_error():
    assert build_way("auto", "auto") == "auto" and build_way("yes", "auto") == "yes"
    assert build_way("auto", "upright") == "no" and build_way("auto", "upside_down") == "yes"
    assert build_way("auto", "side_+y") == "side_+y" and build_way("no", "upright") == "no"
    with pytest.raises(AssemblyError, match="--turn upright and --upside-down yes disagree"):
        build_way("yes", "upright")
    with pytest.raises(AssemblyError, match="--turn: expected one of"):
        build_way("auto", "sideways")
    for bad in ("maybe", "side_+y", "upright"):  # only yes/no/auto, whatever --turn says
        for turn in ("auto", "upright", "side_+y"):
            with pytest.raises(AssemblyError, match="--upside-down: expected one of"):
                build_way(bad, turn)
    assert "auto" in TURN_CHOICES and "side_+y" in TURN_CHOICES


def test_a_part_exactly_a_tolerance_above_the_lowest_is_at_the_bottom_on_every_machine():
    from types import SimpleNamespace

    from pr2_assembly.authoring.assembled_model import _at_bottom

    def cube(name, low):  # a 10 cm cube whose lowest point is at ``low`` in the assembled frame
        pose = np.eye(4)
        pose[2, 3] = low
        mesh = trimesh.creation.box((0.1, 0.1, 0.1)).apply_translation((0, 0, 0.05))
        return SimpleNamespace(name=name, mesh=mesh, assembled=pose)

    parts = [cube("low", 0.7), cube("high", 0.8)]
    assert 0.8 > 0.7 + 0.1  # in floats the high cube misses the tolerance by one bit
    assert _at_bottom(parts, "high", np.eye(4), 0.1)  # on the quantised grid it is exactly at it
    assert not _at_bottom(parts, "high", np.eye(4), 0.1 - 1e-6)


def _assembled(tmp_path, boxes: dict, base=None):
    source = Path(tmp_path) / "assembled"
    source.mkdir()
    for name, (extents, centre) in boxes.items():
        trimesh.creation.box(extents).apply_translation(centre).export(source / f"{name}.stl")
    return assembled_model(read_source(source), load_task(WORLDS / "table"), base, "auto", 1e-3)


def test_a_model_that_orders_upright_still_chooses_upright(tmp_path):
    model = _assembled(
        tmp_path, {"board": ((0.2, 0.1, 0.02), (0, 0, 0.01)), "block": ((0.05,) * 3, (0, 0, 0.045))}
    )
    chosen = ordered_model(model, "auto", Path(tmp_path) / "task")
    assert chosen is model and chosen.orientation == "upright" and chosen.base == "board"
    assert np.array_equal(chosen.turn, np.eye(4))


def test_a_side_without_the_asked_base_at_the_bottom_says_so(tmp_path):
    model = _assembled(
        tmp_path, {"board": ((0.2, 0.1, 0.02), (0, 0, 0.01)), "block": ((0.05,) * 3, (0, 0, 0.045))}
    )
    assert on_side(model, "side_+x", "block") == "base block not at the bottom"  # it ends 7.5 cm short
    side = on_side(model, "side_+x", None)
    assert side.base == "board" and side.orientation == "on its +x side"
    with pytest.raises(AssemblyError) as error:  # that side asked for: bad input, not "no order"
        ordered_model(model, "side_+x", Path(tmp_path) / "task", base="block")
    assert str(error.value) == "--base block: not at the bottom on its +x side"
    assert not isinstance(error.value, NoOrderError) and not (Path(tmp_path) / "task").exists()


@pytest.fixture(scope="module")
def chair():
    """The FurnitureBench chair's assembled model on worlds/table (built once: seconds each)."""
    return fb_on_table("chair")


@needs_files
def test_the_chair_on_its_front_has_no_order_that_stands_with_a_margin(chair, tmp_path):
    """On its front (the seat's front edge on the table, the legs' fronts 1.5 mm above it) the
    seat is the base, but every order either rocks over (the back on seat and both legs, leaning
    1.4 deg on the legs' fronts) or stands on a knife edge (the back on seat and one leg: 0.11
    deg from tipping, 2 deg needed; test_tip_margin.py): one line naming every orientation, and
    no folder."""
    model = chair
    assert model.base == BACK and model.orientation == "upright"  # today's first choice, unchanged
    with pytest.raises(NoOrderError) as error:
        ordered_model(model, "auto", Path(tmp_path) / "chair")
    reason = str(error.value)
    assert "\n" not in reason and "topple together" in reason  # upright: the back and seat
    assert "on its +y side (base chair_seat): " in reason  # the seat, as FurnitureBench keeps it
    front = reason[reason.index("on its +y side") : reason.index("on its +x side")]
    assert "rock over" in front and "stand on a knife edge" in front and "0.11 deg" in front
    assert not (Path(tmp_path) / "chair").exists()


@needs_files
def test_the_chair_asked_on_a_side_without_its_base_at_the_bottom_says_so(chair, tmp_path):
    with pytest.raises(AssemblyError) as error:
        ordered_model(chair, "side_-y", Path(tmp_path) / "chair", base=BACK)
    assert str(error.value) == "--base chair_back: not at the bottom on its -y side"  # the nuts are
    assert not (Path(tmp_path) / "chair").exists()


def test_the_cli_takes_a_turn_and_keeps_upside_down():
    from pr2_assembly.cli.make_task import parser

    args = parser().parse_args(["--assembled", "x", "--out", "y", "--turn", "side_+y"])
    assert args.turn == "side_+y" and args.upside_down == "auto"
    args = parser().parse_args(["--assembled", "x", "--out", "y", "--upside-down", "yes"])
    assert args.turn == "auto" and build_way(args.upside_down, args.turn) == "yes"
    with pytest.raises(SystemExit):
        parser().parse_args(["--assembled", "x", "--out", "y", "--turn", "sideways"])


def test_a_turn_and_upside_down_clash_is_reported_before_the_model_is_read(tmp_path, capsys):
    from pr2_assembly.authoring import make_task
    from pr2_assembly.cli.make_task import main

    out, missing = tmp_path / "out", tmp_path / "no_such_model"  # reading it would fail otherwise
    argv = ["--assembled", str(missing), "--out", str(out), "--turn", "upright", "--upside-down", "yes"]
    assert main(argv) == 1
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["error: make_task: --turn upright and --upside-down yes disagree: give one"]
    assert not out.exists()
    with pytest.raises(AssemblyError, match="disagree"):  # the Python API checks first too
        make_task(missing, out, upside_down="yes", turn="upright")
    assert not out.exists()
