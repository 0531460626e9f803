"""make_task lists an overlap as deep as the task loader measures it at the written goals
(``task_writer.goal_depths``): FCL's capped contact list measured the life-size desk's leg 2 in
its top 1.44 mm in the assembled frame and 2.50 mm in the loader's goal world, which refused
the 1.5 mm listed. Here on the shipped three_blocks world, block b sunk 3 mm into block a."""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass

import pytest
import yaml

from pr2_assembly.authoring import task_making, task_writer
from pr2_assembly.authoring.assembled_contacts import PairContact
from pr2_assembly.authoring.task_making import write_checked
from pr2_assembly.authoring.task_writer import goal_depths
from pr2_assembly.model import load_task, resolve_task_folder
from pr2_assembly.model.errors import AssemblyError

SUNK_M = 0.003


@pytest.fixture()
def sunk(tmp_path):
    """three_blocks with block b's goal 3 mm into block a, the pair listed 1 mm deep."""
    folder = tmp_path / "sunk"
    shutil.copytree(resolve_task_folder("worlds/three_blocks"), folder)
    data = yaml.safe_load((folder / "task.yaml").read_text())
    b = next(p for p in data["parts"] if p["name"] == "block_b")
    b["goal"][2] -= SUNK_M
    data["overlaps"] = [["block_a", "block_b", 0.001]]
    (folder / "task.yaml").write_text(yaml.safe_dump(data))
    return folder, data


def test_a_listed_overlap_shallower_than_the_loader_measures_is_deepened(sunk):
    folder, data = sunk
    with pytest.raises(AssemblyError, match=r"interpenetrate by") as refused:
        load_task(folder)
    measured_mm = float(re.search(r"interpenetrate by ([0-9.]+) mm", str(refused.value)).group(1))
    listed = [PairContact(("block_a", "block_b"), 0.0, 0.001), PairContact(("block_b", "block_c"), 0.0, 0.0)]
    found = goal_depths(folder, listed)
    assert found[0].depth_m * 1000 == pytest.approx(measured_mm, abs=0.006)  # the loader's depth
    assert found[0].depth_m == pytest.approx(SUNK_M, abs=3e-4)
    assert found[1] == listed[1]  # 3 mm apart now: nothing deeper to list
    data["overlaps"] = [["block_a", "block_b", found[0].depth_m + 1e-4]]
    (folder / "task.yaml").write_text(yaml.safe_dump(data))
    assert load_task(folder).part("block_b").goal[2, 3] == pytest.approx(0.675 - SUNK_M)


def test_a_pair_apart_keeps_its_contact(sunk):
    folder, _data = sunk
    apart = PairContact(("block_a", "block_c"), 0.0005, 0.0)
    assert goal_depths(folder, [apart]) == [apart]


@dataclass
class _Design:
    """What write_checked reads of a design: its contacts (the writer is faked below)."""

    contacts: list


def _sunk_writer(data: dict):
    """A write_task writing the sunk three_blocks, its overlaps the design's contacts."""

    def write(design, folder):
        shutil.copytree(
            resolve_task_folder("worlds/three_blocks") / "meshes", folder / "meshes", dirs_exist_ok=True
        )
        listed = [[*c.parts, c.depth_m] for c in design.contacts if c.depth_m > 0.0]
        (folder / "task.yaml").write_text(yaml.safe_dump({**data, "overlaps": listed}))
        return folder

    return write


def test_write_checked_rewrites_the_deeper_overlap_and_leaves_the_design(sunk, tmp_path, monkeypatch):
    _folder, data = sunk
    monkeypatch.setattr(task_writer, "write_task", _sunk_writer(data))
    checked = []  # b sunk into a has no order (a sweep into a blocked): the load is what is tested
    monkeypatch.setattr(task_making, "check_order", checked.append)
    design = _Design([PairContact(("block_a", "block_b"), 0.0, 0.001)])
    task, written = write_checked(design, tmp_path / "out")
    assert design.contacts[0].depth_m == 0.001  # the caller's design is not changed
    assert written.contacts[0].depth_m == pytest.approx(SUNK_M, abs=3e-4)
    assert task.part("block_b").goal[2, 3] == pytest.approx(0.675 - SUNK_M)
    assert load_task(tmp_path / "out").part("block_b").goal[2, 3] == pytest.approx(0.675 - SUNK_M)
    assert not (tmp_path / ".out.writing").exists() and len(checked) == 1


def test_write_checked_leaves_nothing_when_the_order_check_fails(sunk, tmp_path, monkeypatch):
    _folder, data = sunk
    monkeypatch.setattr(task_writer, "write_task", _sunk_writer(data))

    def refused(task):
        raise AssemblyError("no order")

    monkeypatch.setattr(task_making, "check_order", refused)
    design = _Design([PairContact(("block_a", "block_b"), 0.0, 0.001)])
    with pytest.raises(AssemblyError, match="no order"):
        write_checked(design, tmp_path / "out")
    assert design.contacts[0].depth_m == 0.001
    assert not (tmp_path / ".out.writing").exists() and not (tmp_path / "out").exists()


def test_the_goal_penetrations_are_the_loaders_refusal(sunk):
    folder, _data = sunk
    from pr2_assembly.model import task_yaml
    from pr2_assembly.model.task_checks import goal_penetrations

    measured = goal_penetrations(task_yaml.load(folder))
    assert set(measured) <= {("block_a", "block_b"), ("block_b", "block_a")} and measured
    assert max(measured.values()) == pytest.approx(SUNK_M, abs=3e-4)
