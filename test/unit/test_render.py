"""Off-screen step pictures: the camera, the robot state a step leaves, and a drawn scene."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WORLDS
from PIL import Image

from pr2_assembly.arm_planning.arm_types import GripperCommand, MotionSegment, StepMotion, timed_segment
from pr2_assembly.model import load_task
from pr2_assembly.pipeline import render, step_images
from pr2_assembly.robot.robot_model import home

SIZE = render.IMAGE_SIZE_PX


def test_orbit_camera_looks_at_the_focal_point():
    camera = render.Camera.orbit()
    pixels, depth = camera.project(render.FOCAL_POINT[None], SIZE)
    assert pixels[0] == pytest.approx([SIZE[0] / 2, SIZE[1] / 2])
    assert depth[0] == pytest.approx(render.VIEW_DISTANCE_M)
    up, _ = camera.project((render.FOCAL_POINT + np.array([0.0, 0.0, 0.1]))[None], SIZE)
    assert up[0, 1] < SIZE[1] / 2  # world up is image up
    _, behind = camera.project((2 * camera.position - render.FOCAL_POINT)[None], SIZE)
    assert behind[0] < 0.0


def test_robot_links_follow_the_arm_state():
    task = load_task(WORLDS / "three_blocks")
    state = render.RobotState()
    reached = {side: home(side) + 0.3 for side in ("right", "left")}
    moved = render.RobotState(reached, {"right": 0.08, "left": 0.0})
    before, after = render.robot_link_poses(task, state), render.robot_link_poses(task, moved)
    assert np.allclose(before["torso_lift_link"], after["torso_lift_link"])
    assert not np.allclose(before["r_gripper_palm_link"], after["r_gripper_palm_link"])
    gap = np.linalg.norm(
        after["r_gripper_l_finger_tip_link"][:3, 3] - after["r_gripper_r_finger_tip_link"][:3, 3]
    )
    assert gap > np.linalg.norm(
        before["r_gripper_l_finger_tip_link"][:3, 3] - before["r_gripper_r_finger_tip_link"][:3, 3]
    )


def test_advance_takes_the_last_trajectory_point_and_gripper_gap():
    path = np.stack([home("right"), home("right") + 0.2])
    segment = timed_segment("move", ("right",), path)
    grip = MotionSegment("grasp", ("right",), None, (GripperCommand("right", 0.03, 50.0),))
    motion = StepMotion("block_a", ("right",), ("g",), (segment, grip), 2)
    state = step_images.advance(render.RobotState(), motion)
    assert state.q["right"] == pytest.approx(home("right") + 0.2)
    assert state.q["left"] == pytest.approx(home("left")) and state.gap == {"right": 0.03, "left": 0.0}


def test_rendered_scene_shows_robot_and_parts(tmp_path):
    task = load_task(WORLDS / "three_blocks")
    path = render.render(tmp_path / "scene.png", task, render.RobotState(), {}, "three_blocks")
    with Image.open(path) as image:
        assert image.size == SIZE
        pixels = np.asarray(image, dtype=int)
    grey = np.all(np.abs(pixels - np.array(render.ROBOT_RGB) * 255).max(axis=-1, keepdims=True) < 90, axis=-1)
    assert grey.mean() > 0.03  # the PR2 covers a good part of the picture
    for rgb in render.PART_RGBS[: len(task.parts)]:
        hue = np.abs(pixels / 255.0 - np.array(rgb)).max(axis=-1) < 0.12
        assert hue.sum() > 20, rgb  # every part is visible in its colour


def test_the_robot_is_drawn_at_the_station_the_base_drove_to():
    task = load_task(WORLDS / "three_blocks")
    at_start = render.robot_link_poses(task, render.RobotState())
    moved = render.robot_link_poses(task, render.RobotState(base=(1.0, -0.5, np.pi / 2, 0.3)))
    assert np.allclose(moved["base_link"][:2, 3], (1.0, -0.5)) and not np.allclose(
        moved["base_link"], at_start["base_link"]
    )
    assert moved["base_link"][:3, 0] == pytest.approx((0.0, 1.0, 0.0), abs=1e-9)  # facing +y
    lift = moved["torso_lift_link"][2, 3] - at_start["torso_lift_link"][2, 3]
    assert lift == pytest.approx(0.3 - task.robot.torso_height, abs=1e-9)
    # the arm rides on the torso: the same link offset in the base frame
    offset = np.linalg.inv(moved["torso_lift_link"]) @ moved["r_gripper_palm_link"]
    assert np.allclose(offset, np.linalg.inv(at_start["torso_lift_link"]) @ at_start["r_gripper_palm_link"])


def test_a_step_after_a_base_move_gets_a_picture_of_the_base_first(tmp_path):
    from pr2_assembly.model import RobotSetup
    from pr2_assembly.robot.base import planar_pose

    task = load_task(WORLDS / "three_blocks")
    step = type("Step", (), {"part": "block_a", "start": task.part("block_a").initial})()
    motion = StepMotion("block_a", ("right",), ("g",), (), 0)
    images = step_images.StepImages(task, tmp_path, lambda: {})
    try:
        images.on_step(1, step, motion, task.robot)  # the start station: no base picture
        images.on_step(2, step, motion, RobotSetup(planar_pose(-0.3, 0.2, 0.5), 0.25))
        images.on_step(3, step, motion, RobotSetup(planar_pose(-0.3, 0.2, 0.5), 0.25))  # stays
        frames = images.finish(True)
    finally:
        images.close()
    names = [f.name for f in frames]
    assert names == ["step_01_block_a.png", "step_02_block_a_0base.png", "step_02_block_a.png",
                     "step_03_block_a.png", "final.png"]  # fmt: skip
    assert images.state.base == pytest.approx((-0.3, 0.2, 0.5, 0.25))


def test_the_final_frame_of_an_unchanged_state_is_the_last_picture_titled_anew(tmp_path, monkeypatch):
    """The worker draws a state once: the final frame after the last step only gets a new title."""
    task = load_task(WORLDS / "three_blocks")
    drawn = []
    real_draw = render.draw
    monkeypatch.setattr(render, "draw", lambda *a: drawn.append(1) or real_draw(*a))
    state, poses = render.RobotState(), {p.name: p.goal for p in task.parts}
    root = str(task.root.resolve())
    args = (state.q, state.gap, poses)
    first = step_images._render_job(root, str(tmp_path / "step.png"), *args, "step 3")
    final = step_images._render_job(root, str(tmp_path / "final.png"), *args, "assembled")
    moved = {**poses, task.parts[0].name: task.parts[0].initial}
    step_images._render_job(root, str(tmp_path / "other.png"), state.q, state.gap, moved, "other")
    assert len(drawn) == 2
    a, b = (np.asarray(Image.open(p).convert("RGB"), dtype=int) for p in (first, final))
    below_title = slice(60, None)
    assert np.array_equal(a[below_title], b[below_title]) and not np.array_equal(a, b)
