"""The bench command's arguments (issue 28 review): refused out of range before any run, named
exactly, keyed by what the bench reads, and handed to recover as the other benches get them."""

from __future__ import annotations

import pytest
from test_bench_recover_workers import _fake_run

from pr2_assembly.bench import bench_recover
from pr2_assembly.cli import bench as bench_cli
from pr2_assembly.cli import bench_names

REFUSED = [
    (["furniture-bench", "--scale", "0"], "--scale: expected a finite number above 0, got 0.0"),
    (["furniture-bench", "--scale", "-2"], "--scale: expected a finite number above 0, got -2.0"),
    (["furniture-bench", "--scale", "inf"], "--scale: expected a finite number above 0, got inf"),
    (["furniture-bench", "--scale", "nan"], "--scale: expected a finite number above 0, got nan"),
    (["msl", "--msl-budget", "0"], "--msl-budget: expected a finite number above 0, got 0.0"),
    (["all", "--seeds", "0"], "--seeds: expected at least 1, got 0"),
    (["recover", "--seeds", "-1"], "--seeds: expected at least 1, got -1"),
    (["all", "--compare-seeds", "-1"], "--compare-seeds: expected at least 0, got -1"),
    (["ik", "--ik-samples", "0"], "--ik-samples: expected at least 1, got 0"),
    (["msl", "--msl-seeds", "0"], "--msl-seeds: expected at least 1, got 0"),
    (["scale", "--sizes", "abc"], "--sizes: expected integers of at least 2, comma-separated, got 'abc'"),
    (["scale", "--sizes", "2,1"], "--sizes: expected integers of at least 2, comma-separated, got '2,1'"),
    (["scale", "--sizes", "2,,4"], "--sizes: expected integers of at least 2, comma-separated, got '2,,4'"),
]
ACCEPTED = [
    ["all", "--compare-seeds", "0", "--seeds", "1"],
    ["scale", "--sizes", "2, 4"],
    ["furniture-bench", "--scale", "0.5"],
    ["msl", "--msl-budget", "0.01", "--msl-seeds", "1"],
]


@pytest.fixture
def benches(tmp_path, monkeypatch):
    """Every bench faked: the argument lists it was run with; the data folder is ``tmp_path``."""
    ran = []
    for which in bench_cli.BENCHES:
        monkeypatch.setitem(bench_cli.BENCHES, which, lambda args: ran.append(args.argv) or ([], "x"))
    monkeypatch.setattr(bench_cli, "DATA", tmp_path)
    return ran


@pytest.mark.parametrize(("argv", "message"), REFUSED)
def test_an_argument_out_of_range_exits_2_with_one_line_and_runs_nothing(
    tmp_path, benches, capsys, argv, message
):
    with pytest.raises(SystemExit) as exit_:
        bench_cli.main([*argv, "--no-write"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and err[-1] == f"bench: error: {message}"
    assert benches == [] and list(tmp_path.iterdir()) == []  # no run, no partial log


@pytest.mark.parametrize("argv", ACCEPTED)
def test_the_least_values_in_range_are_accepted(benches, argv):
    assert bench_cli.main([*argv, "--no-write"]) == 0 and benches == [[*argv, "--no-write"]]


def _args(argv: list[str]):
    parser = bench_cli.parser()
    args = parser.parse_args(argv)
    args.seeds = bench_names.default_seeds(args.which) if args.seeds is None else args.seeds
    args.variant = bench_names.variant(args, parser)
    return args


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["--scale", "2.0000001"], "scale2.0000001"),  # was scale2, the name of --scale 2's files
        (["--scale", "2"], "scale2"),
        (["--scale", "4.0"], "scale4"),
        (["--scale", "0.5"], "scale0.5"),
        (["--scale", "1e-7"], "scale1e_07"),
        (["--scale", "1.0"], ""),
    ],
)
def test_a_float_is_named_exactly(argv, name):
    assert _args(["furniture-bench", *argv]).variant == name


def test_two_scales_a_shortened_float_would_confuse_have_two_names():
    one, other = (
        _args(["furniture-bench", "--scale", "2"]),
        _args(["furniture-bench", "--scale", "2.0000001"]),
    )
    assert bench_names.partial_path(one, bench_cli.DATA) != bench_names.partial_path(other, bench_cli.DATA)


def test_a_sweep_is_keyed_by_its_bench_worlds_and_the_arguments_it_reads():
    keyed = bench_names.keyed_arguments
    assert keyed(_args(["all", "--scale", "4", "--workers", "2"])) == keyed(_args(["all"]))
    assert keyed(_args(["all"])) == {"which": "all", "worlds": "", "seeds": 20, "compare_seeds": 5}
    assert keyed(_args(["all", "--seeds", "2"])) != keyed(_args(["all"]))
    assert keyed(_args(["furniture-bench", "--scale", "4"]))["scale"] == 4.0
    assert keyed(_args(["task", "--seeds", "3"])) == {"which": "task", "worlds": ""}  # task reads no seeds


def test_worlds_in_another_order_are_one_sweep_of_one_name():
    ab, ba = _args(["all", "--worlds", "a,b"]), _args(["all", "--worlds", "b,a"])
    assert bench_names.section(ab) == bench_names.section(ba) == "all-a-b"
    assert bench_names.keyed_arguments(ab) == bench_names.keyed_arguments(ba)


def test_recover_gets_the_command_s_options(tmp_path, monkeypatch):
    """Its data folder, and the command and machine in its OMPL logs, are the command's."""
    (tmp_path / "worlds" / "w_a").mkdir(parents=True)
    (tmp_path / "worlds" / "w_a" / "task.yaml").write_text("name: w_a\n")
    monkeypatch.setattr(bench_cli, "WORLDS", tmp_path / "worlds")
    monkeypatch.setattr(bench_cli, "DATA", tmp_path / "data")
    monkeypatch.setattr(bench_recover, "run_one", _fake_run)
    monkeypatch.setattr(bench_recover, "plot", lambda rows, path: path)
    got = {}
    monkeypatch.setattr(
        bench_recover.bench_data, "save", lambda label, data, folder=None: got.update(data=folder)
    )
    monkeypatch.setattr(
        bench_recover, "to_database", lambda runs, label, options=None: got.update(options=options)
    )
    argv = ["recover", "--worlds", "w_a", "--seeds", "1", "--workers", "1", "--no-write"]
    assert bench_cli.main(argv) == 0
    assert got["data"] == tmp_path / "data" == got["options"].data_dir
    assert got["options"].command == "rosrun pr2_assembly bench " + " ".join(argv)
    assert got["options"].machine == bench_cli._machine()
