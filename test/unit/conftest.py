"""Shared fixtures: the package root, the worlds, and a scratch copy of a world to break."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
WORLDS = ROOT / "worlds"
WORLD_NAMES = sorted(p.name for p in WORLDS.iterdir() if (p / "task.yaml").is_file())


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
