"""task.yaml's two-handed squeeze (``parts[].squeezes``): it loads into pads the arm planner
turns into pressed closed-gripper tool frames, and every broken entry is one line naming its
field (nothing else of the task changes)."""

from __future__ import annotations

import numpy as np
import pytest

from pr2_assembly.arm_planning import pad_of, pad_tool, squeeze_grasps
from pr2_assembly.model import Grasp, load_task
from pr2_assembly.model.errors import TaskFileError
from pr2_assembly.model.squeeze_hold import Pad, SqueezeHold
from pr2_assembly.robot.squeeze_pads import fingertip_front

HALF = 0.025  # three_blocks' block_a: a 5 cm cube


def _squeeze(**changes) -> dict:
    """A squeeze across block_a's y faces: the right hand on +y presses along -y."""
    entry = {
        "name": "across",
        "right": {"point": [0.0, HALF, 0.0], "normal": [0.0, 1.0, 0.0], "along": [0.0, 0.0, 1.0]},
        "left": {"point": [0.0, -HALF, 0.0], "normal": [0.0, -1.0, 0.0]},
        "depth_m": 0.002,
    }
    for path, value in changes.items():
        node = entry
        keys = [int(k) if k.isdigit() else k for k in path.split("__")]
        for key in keys[:-1]:
            node = node[key]
        if value is KeyError:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    return entry


def _loaded(world_copy, *squeezes):
    _, data, save = world_copy("three_blocks")
    data["parts"][0]["squeezes"] = list(squeezes)
    return load_task(save())


def test_a_squeeze_loads_as_two_pads_pressed_into_their_faces(world_copy):
    task = _loaded(world_copy, _squeeze())
    (hold,) = task.parts[0].squeezes
    assert hold.name == "across" and hold.depth_m == 0.002
    assert hold.width_m == pytest.approx(2 * HALF)
    np.testing.assert_allclose(hold.left.along, [0.0, 0.0, 1.0])  # default: part z on the face
    grasps = squeeze_grasps(hold)
    assert {g.width for g in grasps.values()} == {0.0}  # closed grippers
    for side, sign in (("right", 1.0), ("left", -1.0)):
        tool = grasps[side].tool_in_part
        np.testing.assert_allclose(tool[:3, 0], [0.0, -sign, 0.0], atol=1e-12)  # along -normal
        np.testing.assert_allclose(tool[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)
        assert np.linalg.det(tool[:3, :3]) == pytest.approx(1.0)
        front = tool[:3, 3] + tool[:3, 0] * fingertip_front()[0]
        np.testing.assert_allclose(front, [0.0, sign * (HALF - 0.002), 0.0], atol=1e-12)  # 2 mm in
    assert all(p.squeezes == () for p in task.parts[1:])  # the other parts as before


def test_pads_and_tool_frames_convert_both_ways():
    rng = np.random.default_rng(0)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    along = np.cross(normal, rng.normal(size=3))
    pad = Pad(rng.normal(size=3) * 0.1, normal, along / np.linalg.norm(along))
    back = pad_of(Grasp("g", "any", pad_tool(pad), 0.0))
    for key in ("point", "normal", "along"):
        np.testing.assert_allclose(getattr(back, key), getattr(pad, key), atol=1e-12)
    hold = SqueezeHold("s", pad, Pad(pad.point - 0.12 * normal, -normal, pad.along), 0.001)
    data = hold.as_data()
    assert set(data) == {"name", "right", "left", "depth_m"}
    assert set(data["right"]) == {"point", "normal", "along"}


BROKEN = [
    # (changes to the entry, field named, words in the message)
    ({"right": KeyError}, "parts[block_a].squeezes[0].right", "required key is missing"),
    ({"left__normal": KeyError}, "parts[block_a].squeezes[across].left.normal", "required key is missing"),
    ({"right__point__1": float("nan")}, "parts[block_a].squeezes[across].right.point", "NaN"),
    ({"right__normal": [0.0, 2.0, 0.0]}, "parts[block_a].squeezes[across].right.normal", "unit vector"),
    ({"right__along": [0.0, 1.0, 0.0]}, "parts[block_a].squeezes[across].right.along", "across the normal"),
    ({"left__normal": [1.0, 0.0, 0.0]}, "parts[block_a].squeezes[across].left.normal", "opposite"),
    ({"left__point": [0.0, 0.1, 0.0]}, "parts[block_a].squeezes[across].left.point", "press apart"),
    ({"depth_m": 0.0}, "parts[block_a].squeezes[across].depth_m", "positive"),
    ({"depth_m": 0.05}, "parts[block_a].squeezes[across].depth_m", "at most 0.01"),
    ({"depth_m": "deep"}, "parts[block_a].squeezes[across].depth_m", "expected a number"),
    ({"name": "top y"}, "parts[block_a].squeezes[0].name", "plain name"),
    ({"grip": 1}, "parts[block_a].squeezes[0].grip", "unknown key"),
]


@pytest.mark.parametrize(("changes", "field", "words"), BROKEN)
def test_a_broken_squeeze_is_one_line_naming_its_field(world_copy, changes, field, words):
    with pytest.raises(TaskFileError) as info:
        _loaded(world_copy, _squeeze(**changes))
    message = str(info.value)
    assert "\n" not in message and "task.yaml" in message
    assert field in message and words in message, message


def test_squeezes_must_be_a_list_with_names_of_their_own(world_copy):
    _, data, save = world_copy("three_blocks")
    for value, message in (
        ({"name": "x"}, r"parts\[block_a\].squeezes: expected a list"),
        ([_squeeze(), _squeeze()], r"squeezes\[1\].name: expected a new plain name"),
        ([_squeeze(name="top_y")], r"squeezes\[0\].name: expected a new plain name"),  # a grasp's
    ):
        data["parts"][0]["squeezes"] = value
        with pytest.raises(TaskFileError, match=message):
            load_task(save())


def test_a_part_with_grasps_and_squeezes_plans_its_squeezes_only_as_squeezes(world_copy, monkeypatch):
    """Listed grasps first, as pinches; then the squeezes, by the squeeze motion, never as a
    pinch of two closed (width 0) grippers."""
    from pr2_assembly.arm_planning import arm_planner
    from pr2_assembly.arm_planning.arm_types import Failure
    from pr2_assembly.model.errors import ErrorCode
    from pr2_assembly.model.plan_types import PartPath, Step

    task = _loaded(world_copy, _squeeze())
    part = task.parts[0]
    pinched, squeezes = [], []

    def fail(label):
        return Failure(ErrorCode.UNREACHABLE, "stub", "carry", 0, label)

    monkeypatch.setattr(arm_planner, "_try_candidate", lambda *a, **k: pinched.append(a[4]) or fail("p"))
    monkeypatch.setattr(arm_planner, "squeeze_step", lambda *a, **k: squeezes.append(a[1].name) or fail("s"))
    step = Step(part.name, "build", part.initial, part.goal, np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))
    path = PartPath(part.name, np.array([part.initial, part.goal]), ("transfer",) * 2, 0.0, 0.0, 0.0, 0.0)
    result = arm_planner.plan_step(arm_planner.make_planner(task), step, path)
    assert isinstance(result, Failure) and squeezes == [part.name]
    assert pinched and all(g.name != "across" for c in pinched for g in c.grasps.values())
