"""The files two benches may write at once (issue 28 review): RESULTS.md, read and rewritten
under a lock, a section found by its exact name; a figure replaced whole or not at all; and a
task bundle whose bytes depend on its files only."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

from pr2_assembly.bench import bench_plots, sweep
from pr2_assembly.cli import bench as bench_cli


def test_a_section_is_found_by_its_exact_name(tmp_path):
    """A variant's ``.`` is a character, not any character: ``budget2.5`` is not ``budget2x5``."""
    results = tmp_path / "RESULTS.md"
    bench_cli.write_section("msl-budget2x5", "## x5", results)
    bench_cli.write_section("msl-budget2.5", "## 2.5", results)
    bench_cli.write_section("msl-budget2.5", "## 2.5 again", results)
    text = results.read_text()
    assert "## x5" in text and "## 2.5 again" in text and "## 2.5\n" not in text


def test_results_md_is_read_under_the_lock_another_bench_holds(tmp_path, monkeypatch):
    """Another bench holding ``RESULTS.md.lock`` writes its section before this one's lock is
    granted (faked: at the call to flock): this bench reads the file after, so keeps it."""
    results = tmp_path / "RESULTS.md"
    bench_cli.write_section("first", "## first", results)
    real_flock, locked = fcntl.flock, []

    def flock(file, operation):
        if operation == fcntl.LOCK_EX and not locked:
            locked.append(file.name)
            results.write_text(bench_cli._with_section(results.read_text(), "other", "## other"))
        return real_flock(file, operation)

    monkeypatch.setattr(fcntl, "flock", flock)
    bench_cli.write_section("mine", "## mine", results)
    assert locked == [str(tmp_path / "RESULTS.md.lock")]
    assert all(f"## {name}" in results.read_text() for name in ("first", "other", "mine"))


def test_a_figure_whose_drawing_fails_leaves_the_old_one_whole(tmp_path, monkeypatch):
    path = tmp_path / "plots" / "fb.png"
    plt = bench_plots._pyplot()
    bench_plots._save(plt.subplots()[0], path)
    old = path.read_bytes()
    assert old.startswith(b"\x89PNG") and oct(path.stat().st_mode & 0o777) == "0o644"
    fig = plt.subplots()[0]

    def half_drawn(out, **_kwargs):
        if isinstance(out, (str, os.PathLike)):  # drawn straight into the figure's file
            Path(out).write_bytes(b"\x89PNG half")
        else:
            out.write(b"\x89PNG half")
        raise RuntimeError("killed while drawing")

    monkeypatch.setattr(fig, "savefig", half_drawn)
    with pytest.raises(RuntimeError, match="killed while drawing"):
        bench_plots._save(fig, path)
    assert path.read_bytes() == old and sorted(p.name for p in path.parent.iterdir()) == ["fb.png"]


def test_a_folder_packed_twice_gives_the_same_bytes(tmp_path):
    (tmp_path / "task" / "meshes").mkdir(parents=True)
    (tmp_path / "task" / "task.yaml").write_text("name: t\n")
    (tmp_path / "task" / "meshes" / "a.stl").write_bytes(b"solid a\n")
    first = sweep.bundle(tmp_path / "task")
    os.utime(tmp_path / "task" / "task.yaml", (1, 1))  # another time: the same files
    again = sweep.bundle(tmp_path / "task")
    assert first == again and first.data[4:8] == b"\0\0\0\0"  # gzip's own time: 0
    unpacked = sweep.unpack(again, tmp_path / "out")
    assert (unpacked / "meshes" / "a.stl").read_bytes() == b"solid a\n"
