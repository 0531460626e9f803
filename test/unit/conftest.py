"""Shared fixtures: the package root, the worlds, a scratch copy of a world to break, and a
near-singular arm configuration."""

from __future__ import annotations

import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
WORLDS = ROOT / "worlds"
WORLD_NAMES = sorted(p.name for p in WORLDS.iterdir() if (p / "task.yaml").is_file())
# the worlds the base must move in: wide_table and two_tables (pr2_assembly.scenes.MOBILE_WORLDS,
# whose island_table is a scene within reach), tall_shelf and the kit's full-size tables
MOBILE_WORLD_NAMES = {
    "wide_table",
    "two_tables",
    "tall_shelf",
    "kit_side_table_full",
    "kit_coffee_table_full",
}
FIXED_BASE_WORLD_NAMES = [n for n in WORLD_NAMES if n not in MOBILE_WORLD_NAMES]

# A right-arm configuration with the wrist nearly straight (flex -0.157 rad, the soft limit is
# -0.1) from which a 1 cm tool step along NEAR_SINGULAR_STEP needs a 0.36 rad joint step.
NEAR_SINGULAR_Q = np.array([-0.785, 0.563, -0.022, -0.622, 2.111, -0.157, -2.166])
NEAR_SINGULAR_STEP = 0.01 * np.array([0.5579, -0.4187, -0.7166])


def default_sigint() -> None:
    """``preexec_fn`` of a child that is sent SIGINT: SIGINT back to its default, so the child's
    Python raises KeyboardInterrupt. A suite started with SIGINT ignored (under nohup, or with
    ``&`` from a script) passes the ignore on to every child, and ``restore_signals`` does not
    restore SIGINT."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def python_sigint():
    """Python's own SIGINT handler (KeyboardInterrupt) during the test, as in an interactive run,
    also when the suite was started with SIGINT ignored; the inherited handler after it."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.fixture
def world_copy(tmp_path):
    """Copy a world into tmp and return (folder, data, save) to edit its task.yaml."""

    def make(name: str = "three_blocks"):
        folder = tmp_path / name
        shutil.copytree(WORLDS / name, folder)
        data = yaml.safe_load((folder / "task.yaml").read_text())

        def save(new_data=None):
            (folder / "task.yaml").write_text(yaml.safe_dump(new_data if new_data is not None else data))
            return folder

        return folder, data, save

    return make


def scene_world(task):
    """A CollisionWorld of the task's obstacles and every part at its initial pose (grasp screening)."""
    from pr2_assembly.model.collision import CollisionWorld

    world = CollisionWorld()
    for obstacle in task.obstacles:
        world.add(obstacle.name, obstacle.mesh, obstacle.pose)
    for part in task.parts:
        world.add(part.name, part.mesh, part.initial)
    return world
