"""The world comparator of the reproduction tests: float noise and renamed or reordered grasps
pass, a moved pose, a missing grasp, a changed connection or overlap fail."""

from __future__ import annotations

import copy
import math

import pytest
from conftest import WORLDS
from world_meaning import assert_same_world, read_world, world_differences

WORLD = read_world(WORLDS / "kit_nightstand")  # grasps on every moving part, an overlap-free kit


def _moving(data: dict) -> dict:
    return next(p for p in data["parts"] if p["grasps"])


def _noisy(data: dict) -> dict:
    """``data`` as another CPU writes it: 1e-10 off, -0.0, an angle of pi as -pi, grasps reordered
    and renamed."""
    noisy = copy.deepcopy(data)
    for part in noisy["parts"]:
        part["initial"] = [v + 1e-10 for v in part["initial"]]
        part["goal"] = [-0.0 if v == 0.0 else v for v in part["goal"]]
        renamed = {g["name"]: f"h{k}" for k, g in enumerate(reversed(part["grasps"]))}
        part["grasps"] = [
            {
                **g,
                "name": renamed[g["name"]],
                "pose": [-math.pi if abs(v - math.pi) < 1e-8 else v for v in g["pose"]],
            }
            for g in reversed(part["grasps"])
        ]
        part["grasp_pairs"] = [[renamed[n] for n in pair] for pair in part.get("grasp_pairs", [])]
    return noisy


def test_float_noise_and_renamed_reordered_grasps_are_the_same_world():
    assert world_differences(_noisy(WORLD), WORLD) == []


def test_a_folder_is_the_same_world_as_itself():
    assert_same_world(WORLDS / "kit_nightstand", WORLDS / "kit_nightstand", with_name=True)


def _moved(data):
    _moving(data)["initial"][0] += 2e-6


def _turned(data):
    _moving(data)["goal"][5] += 2e-6


def _grasp_dropped(data):
    _moving(data)["grasps"].pop()


def _grasp_moved(data):
    _moving(data)["grasps"][0]["pose"][2] += 1e-5


def _grasp_for_another_arm(data):
    grasp = _moving(data)["grasps"][0]
    grasp["arm"] = "right" if grasp["arm"] != "right" else "left"


def _connected(data):
    data["connections"] = [{"parts": ["top", "shelf"], "kind": "screw"}]


def _not_fastened(data):
    data["fasten"] = "none"


def _overlap_added(data):
    data["overlaps"] = [["top", "leg_1", 0.002]]


def _part_renamed(data):
    data["parts"][-1]["name"] = "other"


def _obstacle_moved(data):
    data["obstacles"][0]["pose"][1] += 1e-5


@pytest.mark.parametrize(
    "change",
    [
        _moved,
        _turned,
        _grasp_dropped,
        _grasp_moved,
        _grasp_for_another_arm,
        _connected,
        _not_fastened,
        _overlap_added,
        _part_renamed,
        _obstacle_moved,
    ],
)
def test_a_real_change_is_another_world(change):
    changed = copy.deepcopy(WORLD)
    change(changed)
    assert world_differences(changed, WORLD)
    assert world_differences(_noisy(changed), WORLD)  # also through the noise


def test_grasp_pairs_are_compared_through_the_matched_grasps():
    paired = copy.deepcopy(WORLD)
    part = _moving(paired)
    part["grasp_pairs"] = [[part["grasps"][0]["name"], part["grasps"][1]["name"]]]
    renamed = _noisy(paired)  # the pair's grasps under their new names
    assert _moving(renamed)["grasp_pairs"] != part["grasp_pairs"]
    assert world_differences(renamed, paired) == []
    _moving(renamed)["grasp_pairs"][0].reverse()  # right and left swapped
    assert world_differences(renamed, paired)
