"""Two sweeps of one bench with other arguments write other files (issue 28).

``bench furniture-bench --scale 1`` and ``--scale 4`` (or other ``--seeds``) wrote the same
``bench/data/furniture_bench.json`` and ``.db``, OMPL logs, figure, partial log and RESULTS.md
section. Each sweep's files are now named by the arguments that tell it from the default sweep
(``furniture_bench-scale4``); the default sweep keeps its names. make_task and the pipeline are
faked: a task folder that says its scale, and a run that records its job.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ompl_runs import experiment_runs

from pr2_assembly.bench import bench_furniture_bench, ompl_db
from pr2_assembly.bench.partial import read_records
from pr2_assembly.cli import bench as bench_cli
from pr2_assembly.cli import bench_names

STOP = {"at": None, "calls": None}


def _made(model: str, scale: float, out: Path, _scene: Path) -> str:
    if model != "stool":
        return "no"
    out.mkdir(parents=True)
    (out / "task.yaml").write_text(f"name: stool\nscale: {scale}\n")
    return ""


def _run(job):
    folder, seed, method, planner = job
    scale = (Path(folder) / "task.yaml").read_text().split("scale: ")[1].strip()
    if [scale, seed] == STOP["at"]:
        raise KeyboardInterrupt
    with open(STOP["calls"], "a") as calls:
        calls.write(json.dumps([scale, seed]) + "\n")
    run = {"world": "stool", "seed": seed, "method": method, "planner": planner}
    return run | {"success": True, "message": "", "max_err_m": float(scale) / 1000}


def _args(argv: list[str]):
    parser = bench_cli.parser()
    args = parser.parse_args(argv)
    args.seeds = bench_names.default_seeds(args.which) if args.seeds is None else args.seeds
    args.argv, args.partial, args.variant = argv, None, bench_names.variant(args, parser)
    return args


def test_the_default_sweep_of_every_bench_keeps_its_names():
    for which in bench_cli.BENCHES:
        args = _args([which])
        assert (args.variant, bench_names.section(args)) == ("", which)
    assert _args(["recover", "--seeds", "5"]).variant == ""  # recover's own default
    assert _args(["furniture-bench", "--scale", "1.0", "--seeds", "20"]).variant == ""


def test_a_sweep_of_other_arguments_is_named_by_them():
    scaled = _args(["furniture-bench", "--scale", "4", "--workers", "2"])
    assert scaled.variant == "scale4" and bench_names.section(scaled) == "furniture-bench-scale4"
    assert bench_names.partial_path(scaled, bench_cli.DATA).name == "furniture-bench-scale4.partial.jsonl"
    assert bench_cli._options(scaled).named("furniture_bench") == "furniture_bench-scale4"
    some = _args(["all", "--worlds", "table,chair", "--seeds", "2", "--compare-seeds", "0"])
    assert bench_names.section(some) == "all-chair-table-seeds2-compare0"  # the worlds sorted
    assert _args(["scale", "--sizes", "2,4,8"]).variant == "sizes2_4_8"
    assert _args(["msl", "--msl-budget", "2.5"]).variant == "budget2.5"
    assert _args(["recover", "--seeds", "20"]).variant == "seeds20"
    assert _args(["task", "--seeds", "3"]).variant == ""  # task reads no seeds
    # only its own figures: the default sweeps' are redrawn by every bench, not this one's
    assert bench_names.its_own("furniture_bench-scale4", scaled)
    assert not bench_names.its_own("furniture_bench", scaled)
    assert bench_names.its_own("furniture_bench", _args(["furniture-bench"]))
    assert bench_names.its_own("all_success_and_stages", _args(["all"]))
    assert not bench_names.its_own("all_success_and_stages", _args(["all", "--seeds", "2"]))


@pytest.fixture
def faked(tmp_path, monkeypatch):
    monkeypatch.setattr(bench_furniture_bench, "_make", _made)
    monkeypatch.setattr(bench_furniture_bench, "run_one", _run)
    drawn = []
    monkeypatch.setattr(bench_furniture_bench, "plot", lambda rows, scale, path: drawn.append(path.name))
    monkeypatch.setattr(bench_cli, "DATA", tmp_path / "data")
    monkeypatch.setattr(ompl_db, "OUT_DIR", tmp_path / "out")
    monkeypatch.setitem(STOP, "calls", tmp_path / "calls.txt")
    monkeypatch.setitem(STOP, "at", None)
    return drawn


def _database(path: Path) -> list[tuple]:
    return experiment_runs(path, ("seed", "max_position_error"))


def test_two_scales_keep_their_own_data_and_saved_runs(tmp_path, faked):
    bench = ["furniture-bench", "--seeds", "2", "--no-write", "--workers", "1"]
    STOP["at"] = ["4.0", 1]  # the scale-4 sweep stops after its first run: its log keeps it
    assert bench_cli.main([*bench, "--scale", "4"]) == 130
    saved = tmp_path / "data" / "furniture-bench-seeds2-scale4.partial.jsonl"
    assert len(read_records(saved)[0]) == 1 + 8 + 1  # the header, 8 make_task, a run
    STOP["at"] = None
    assert bench_cli.main([*bench, "--scale", "1"]) == 0  # another log: neither refused nor dropped
    assert len(read_records(saved)[0]) == 10
    assert bench_cli.main([*bench, "--scale", "4", "--resume"]) == 0
    calls = [json.loads(line) for line in STOP["calls"].read_text().splitlines()]
    assert calls == [["4.0", 0], ["1.0", 0], ["1.0", 1], ["4.0", 1]]  # no run twice
    data = tmp_path / "data"
    assert _database(data / "furniture_bench-seeds2.db") == [("stool", 0, 0.001), ("stool", 1, 0.001)]
    assert _database(data / "furniture_bench-seeds2-scale4.db") == [("stool", 0, 0.004), ("stool", 1, 0.004)]
    one, four = (json.loads((data / f"furniture_bench-seeds2{s}.json").read_text()) for s in ("", "-scale4"))
    assert (one["scale"], four["scale"]) == (1.0, 4.0)
    assert faked == ["furniture_bench-seeds2.png", "furniture_bench-seeds2-scale4.png"]
    logs = sorted(p.relative_to(tmp_path / "out").as_posix() for p in (tmp_path / "out").rglob("*.log"))
    assert logs == [
        "furniture_bench-seeds2-scale4/ompl_logs/stool.verified_RRTConnect.log",
        "furniture_bench-seeds2/ompl_logs/stool.verified_RRTConnect.log",
    ]
    assert not list(data.glob("*.partial.jsonl"))  # each removed by its own sweep at its end
