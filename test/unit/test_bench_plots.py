"""Bench raw data and the figures drawn from it (no bench is run: data shaped like theirs)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from pr2_assembly.bench import bench_data, bench_plots


def _all_runs(rng) -> dict:
    runs = []
    for world in ("table", "bookshelf"):
        for seed in range(3):
            stages = {f"{s}_s": float(rng.uniform(0.1, 5.0)) for s in bench_plots.STAGES}
            runs.append({"world": world, "seed": seed, "method": "verified", "planner": "RRTConnect",
                         "success": seed != 2 or world == "table", **stages})  # fmt: skip
    return {"seeds": 3, "runs": runs}


def test_saved_data_round_trips_and_has_no_nan(tmp_path):
    data = {"runs": [{"max_err_m": float("nan"), "ok": np.bool_(True), "t": np.float64(1.5)}]}
    path = bench_data.save("all", data, tmp_path)
    assert "NaN" not in path.read_text()
    assert bench_data.load("all", tmp_path) == {"runs": [{"max_err_m": None, "ok": True, "t": 1.5}]}
    assert bench_data.load("object", tmp_path) is None


def test_every_figure_is_drawn_from_its_data(tmp_path):
    rng = np.random.default_rng(0)
    bench_data.save("all", _all_runs(rng), tmp_path)
    plans = [{"world": w, "planner": "RRTConnect", "seed": s, "parts": n, "success": s < 4,
              "planning_time_s": float(rng.uniform(0.1, 2.0))}
             for w, n in (("three_blocks", 3), ("table", 5)) for s in range(5)]  # fmt: skip
    bench_data.save("object", {"plans": plans}, tmp_path)
    times = {key: rng.lognormal(math.log(0.1), 0.5, 500).tolist() for key, _ in bench_plots.IK_SOLVERS}
    (tmp_path / "ik_times.json").write_text(json.dumps(times))
    sizes = [{"kind": kind, "n": n, "parts": n + 4, "message": "",
              **{f"{s}_s": 0.5 * (n + 4) for s in ("make_task", "task", "base")}}
             for kind in ("shelf", "table") for n in (2, 4, 8)]  # fmt: skip
    bench_data.save("scale", {"runs": sizes}, tmp_path)
    paths = bench_plots.draw(data_dir=tmp_path, plots_dir=tmp_path / "plots")
    assert sorted(p.name for p in paths) == sorted(name for name, _ in bench_plots.PLOTS.values())
    for path in paths:
        with Image.open(path) as image:
            assert image.width > 500 and image.height > 300
            assert len(np.unique(np.asarray(image.convert("RGB")).reshape(-1, 3), axis=0)) > 20
    links = bench_plots.markdown(paths, tmp_path)
    assert links.count("](plots/") == len(bench_plots.PLOTS)


def test_missing_data_skips_its_figure(tmp_path):
    assert bench_plots.draw(data_dir=tmp_path, plots_dir=tmp_path / "plots") == []


def test_the_bench_command_line_parses_every_bench_and_its_options():
    """``rosrun pr2_assembly bench`` builds its parser (a duplicated option broke every bench)."""
    from pr2_assembly.cli import bench

    for which in bench.BENCHES:
        assert bench.parser().parse_args([which]).which == which
    args = bench.parser().parse_args(["all", "--seeds", "3", "--compare-seeds", "1", "--worlds", "table"])
    assert (args.seeds, args.compare_seeds, args.worlds) == (3, 1, "table")
    argv = ["kit", "--workers", "2", "--scheduler", "tcp://node:8786", "--out", "o"]
    args = bench.parser().parse_args(argv)
    assert (args.workers, args.scheduler, args.out) == (2, "tcp://node:8786", "o")
    assert bench.parser().parse_args(["all"]).workers is None  # None: one worker a core


def test_no_workers_is_a_one_line_error(capsys):
    from pr2_assembly.cli import bench

    with pytest.raises(SystemExit) as stop:
        bench.main(["all", "--workers", "0", "--no-write"])
    assert stop.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last == "bench: error: --workers: expected at least 1, got 0"


def test_a_bench_section_links_the_figures_it_drew(tmp_path):
    """Only the figures written since the bench started are linked from its section."""
    import os
    import time

    from pr2_assembly.cli import bench as cli

    old, new = tmp_path / "old.png", tmp_path / "recover-a-b.png"
    old.write_bytes(b"png")
    os.utime(old, (time.time() - 60, time.time() - 60))
    since = time.time() - 1
    new.write_bytes(b"png")
    assert cli.drawn_since(since, tmp_path) == [new]


def test_a_bench_links_only_its_own_figures():
    """Two benches at once: each section links the figure named for its bench and worlds."""
    from types import SimpleNamespace

    from pr2_assembly.cli import bench_names as cli

    fixed = SimpleNamespace(which="recover", worlds="table,chair", variant="")
    assert cli.its_own("recover-chair-table", fixed)
    assert not cli.its_own("recover-kit_chair-kit_stool", fixed)
    assert cli.its_own("recover", SimpleNamespace(which="recover", worlds="", variant=""))
