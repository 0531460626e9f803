"""make_task's swap of a checked task into an existing folder (:func:`task_writer.swap_in`):
only the writer's files are replaced, other files stay, and a failed swap leaves the old task whole."""

from __future__ import annotations

from pathlib import Path

import pytest

from pr2_assembly.authoring import task_writer


def _folder(root: Path, name: str, mesh: str, text: str) -> Path:
    folder = root / name
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / mesh).write_text(text)
    (folder / "task.yaml").write_text(f"meshes: [{mesh}]\n")
    return folder


def test_swap_replaces_the_writers_files_and_keeps_the_users(tmp_path):
    out = _folder(tmp_path, "out", "old.obj", "old")
    (out / "notes.txt").write_text("mine")
    staging = _folder(tmp_path, ".out.writing", "new.obj", "new")
    task_writer.swap_in(staging, out)
    assert sorted(p.name for p in (out / "meshes").iterdir()) == ["new.obj"]
    assert (out / "task.yaml").read_text() == "meshes: [new.obj]\n"
    assert (out / "notes.txt").read_text() == "mine"
    assert not staging.exists() and not (out / ".meshes.old").exists()


def test_a_failed_swap_leaves_the_old_task_whole(tmp_path, monkeypatch):
    out = _folder(tmp_path, "out", "old.obj", "old")
    staging = _folder(tmp_path, ".out.writing", "new.obj", "new")

    def crash(self, target):
        raise OSError("disk full")

    monkeypatch.setattr(Path, "replace", crash)
    with pytest.raises(OSError):
        task_writer.swap_in(staging, out)
    assert (out / "task.yaml").read_text() == "meshes: [old.obj]\n"
    assert sorted(p.name for p in (out / "meshes").iterdir()) == ["old.obj"]
    assert not (out / ".meshes.old").exists()
