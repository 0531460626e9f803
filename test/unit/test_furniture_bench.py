"""FurnitureBench's real files: the importer (poses read with ast, slots, up from the base
part's reset pose) and its models' contacts as the loader measures them.

Skipped when the wheel's files are not fetched (``make setup`` runs tools/fetch_furniture_bench.sh).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from pr2_assembly.authoring.assembled_contacts import pair_contacts
from pr2_assembly.authoring.fb_files import PoseReader, rotation_order
from pr2_assembly.authoring.furniture_bench import MODELS, assign_slots, files_root, furniture_bench_source
from pr2_assembly.model.errors import TaskFileError

PARTS = {
    "cabinet": 4,
    "chair": 6,
    "desk": 5,
    "drawer": 3,
    "lamp": 3,
    "round_table": 3,
    "square_table": 5,
    "stool": 4,
}

pytestmark = pytest.mark.skipif(
    not (files_root() / "furniture_bench" / "config.py").is_file(),
    reason="FurnitureBench files not fetched (make setup)",
)


def test_get_mat_convention_is_read_from_the_package():
    package = files_root() / "furniture_bench"
    order = rotation_order(package / "utils" / "pose.py")
    assert order == "zyx"  # rot_mat: R = Rz @ Ry @ Rx
    import ast

    call = ast.parse("get_mat([0.1, -0.2, 0.3], [0.4, -np.pi / 2, 1.0])").body[0].value
    pose = PoseReader(package / "x.py", order).pose(call)
    x, y, z = 0.4, -np.pi / 2, 1.0
    rx = np.array([[1, 0, 0], [0, np.cos(x), -np.sin(x)], [0, np.sin(x), np.cos(x)]])
    ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    rz = np.array([[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]])
    np.testing.assert_allclose(pose[:3, :3], rz @ ry @ rx, atol=1e-12)
    np.testing.assert_allclose(pose[:3, 3], [0.1, -0.2, 0.3])


@pytest.mark.parametrize("model", MODELS)
def test_every_model_imports_with_parts_in_distinct_slots_and_whole_meshes(model):
    parts = furniture_bench_source(model)
    assert len(parts) == PARTS[model]
    origins = np.array([p.assembled[:3, 3] for p in parts])
    gaps = np.linalg.norm(origins[:, None] - origins[None], axis=2) + np.eye(len(parts))
    assert gaps.min() > 1e-3  # no two parts share a slot
    for part in parts:  # merged by position: the OBJs' texture seams made 5,000+ loose pieces a part
        assert part.mesh.body_count < 10, part.name


# FurnitureBench's pose file seats the cabinet's left door 4.75 mm lower on its hinge rod than the
# right one (x -0.02275 against -0.0275 m): its underside crosses the body's end wall, 6.1 mm as
# the loader measures it (FCL's EPA on the two faces; exactly 3.75 mm, test_cabinet_doors.py). The
# data, not a frame error: every other pair is within 0.1 mm.
GROOVED = {"cabinet": "the left door's pose crosses the body's end wall (6.1 mm measured)"}


@pytest.mark.parametrize(
    "model",
    [
        pytest.param(m, marks=pytest.mark.xfail(reason=GROOVED[m], strict=True)) if m in GROOVED else m
        for m in MODELS
    ],
)
def test_assembled_parts_meet_within_the_threads_depth(model):
    """The frame check: assembled as read (base part's reset up turned z-up), every part touches
    a neighbour and no pair interpenetrates deeper than a thread or a press fit (2.5 mm); a wrong rotation
    convention or a part in a wrong slot leaves parts floating or centimetres deep."""
    parts = furniture_bench_source(model)
    contacts = pair_contacts({p.name: p.world_mesh(np.eye(4)) for p in parts}, 1e-3)
    touching = {n for c in contacts for n in c.parts}
    assert touching == {p.name for p in parts}
    assert max(c.depth_m for c in contacts) < 2.5e-3


def test_square_table_is_z_up_with_legs_on_one_side_of_the_top():
    parts = {p.name: p for p in furniture_bench_source("square_table")}
    top = parts.pop("square_table_top")
    (top_low, top_high) = top.world_mesh(np.eye(4)).bounds[:, 2]
    for leg in parts.values():  # threaded ends in the top's holes, the legs standing up from it
        low, high = leg.world_mesh(np.eye(4)).bounds[:, 2]
        assert top_low < low < top_high and high > top_high + 0.05
    xy = np.array([p.assembled[:2, 3] for p in parts.values()])
    assert sorted(map(tuple, np.sign(xy).astype(int))) == [(-1, -1), (-1, 1), (1, -1), (1, 1)]


@pytest.mark.parametrize("model", [m for m in MODELS if m != "chair"])
def test_a_model_stands_as_its_base_part_lies_at_reset(model):
    """Part 0 stays put while FurnitureBench assembles the others onto it, lying as its
    ``reset_ori`` says: so it is at the bottom of the model (within a thread's depth). Not the
    chair: its seat lies at reset as it is used, its legs and back reach below it when built
    (make_task's own base and turn rule takes over)."""
    parts = furniture_bench_source(model)
    lows = [p.world_mesh(np.eye(4)).bounds[0, 2] for p in parts]
    assert lows[0] <= min(lows) + 2.5e-3


def test_round_table_top_lies_flat_and_the_lamp_stands_on_its_base():
    """Taken as y-up, the round table lay on its side and the lamp stood on its head."""
    table = {p.name: p.world_mesh(np.eye(4)) for p in furniture_bench_source("round_table")}
    extents = table["round_table_top"].extents
    assert extents[2] < 0.05 < min(extents[:2])  # a 20 cm disc, 3.2 cm thick, lying flat
    lamp = {p.name: p.world_mesh(np.eye(4)).bounds[:, 2] for p in furniture_bench_source("lamp")}
    assert lamp["lamp_base"][0] < lamp["lamp_bulb"][0] < lamp["lamp_hood"][0]
    assert lamp["lamp_hood"][1] == max(b[1] for b in lamp.values())


def test_scale_scales_meshes_and_positions_not_rotations():
    small, large = (furniture_bench_source("stool", s) for s in (1.0, 4.0))
    for a, b in zip(small, large):
        np.testing.assert_allclose(b.assembled[:3, :3], a.assembled[:3, :3], atol=1e-9)
        np.testing.assert_allclose(b.assembled[:3, 3], 4.0 * a.assembled[:3, 3], atol=1e-9)
        np.testing.assert_allclose(b.mesh.extents, 4.0 * a.mesh.extents, rtol=1e-9)


def test_slots_are_assigned_so_alike_parts_do_not_share_one():
    eye, near, far = np.eye(4), np.eye(4), np.eye(4)
    near[0, 3], far[0, 3] = 0.1, 0.2
    slots = {0: [eye], 1: [eye, near, far], 2: [eye, near, far]}  # alike parts share a list
    chosen = assign_slots(slots)
    assert chosen[1][0, 3] == pytest.approx(0.1) and chosen[2][0, 3] == pytest.approx(0.2)
    with pytest.raises(TaskFileError, match="own slot"):
        assign_slots({0: [eye], 1: [eye]})


def test_a_pose_the_reader_does_not_know_is_a_one_line_error(tmp_path):
    package = tmp_path / "files" / "furniture_bench"
    shutil.copytree(files_root() / "furniture_bench", package)
    model = package / "furniture" / "lamp.py"
    model.write_text(model.read_text().replace("get_mat([0, -0.0678, 0]", "make_pose([0, -0.0678, 0]"))
    with pytest.raises(TaskFileError, match=r"lamp\.py.*line \d+.*get_mat") as error:
        furniture_bench_source("lamp", root=tmp_path / "files")
    assert "\n" not in str(error.value)


def test_unknown_model_and_bad_scale_are_one_line_errors():
    with pytest.raises(TaskFileError, match="unknown model 'sofa'"):
        furniture_bench_source("sofa")
    with pytest.raises(TaskFileError, match="positive"):
        furniture_bench_source("stool", 0.0)
