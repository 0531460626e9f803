"""``rosrun pr2_assembly bench task|object|ik|sim|msl|all|kit|scale|recover|furniture-bench|plots``:
run a benchmark, print its table and its last line, and rewrite that benchmark's section of
``bench/RESULTS.md`` (atomically).
Benches save their raw data under ``bench/data/``; ``plots`` (and every bench after its run)
redraws the figures in ``bench/plots/`` from it and rewrites the plots section that links them.
A sweep saves each finished run at once to
``bench/data/<bench>[-<worlds>][-<variant>].partial.jsonl`` (:mod:`.bench_names`; under ``--out``
when given; removed when the bench ends); ``--resume`` reuses the runs saved there by a stopped
sweep of the same arguments, code and libraries, and runs only the others; ``--fresh`` drops
them. A file holding runs is used only with one of the two."""

from __future__ import annotations

import argparse
import datetime
import fcntl
import os
import platform
import re
import signal
import sys
import time
from pathlib import Path

from pr2_assembly.bench import stopping
from pr2_assembly.bench.partial import PartialLog, PartialLogError
from pr2_assembly.cli import bench_names
from pr2_assembly.cli.bench_names import default_seeds, its_own, variant
from pr2_assembly.model import PACKAGE_ROOT
from pr2_assembly.pipeline import write_text_atomic

RESULTS = PACKAGE_ROOT / "bench" / "RESULTS.md"
DATA = PACKAGE_ROOT / "bench" / "data"
WORLDS = PACKAGE_ROOT / "worlds"


def _machine() -> str:
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    return f"{os.cpu_count()} cores ({cpu}), Python {platform.python_version()}, {platform.platform()}"


def _load(before: float) -> str:
    """The 1-minute load average before and after a run (2 cores: above ~2 means shared)."""
    return f"load average {before:.1f} before, {os.getloadavg()[0]:.1f} after"


def _cell(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _table(rows: list[dict]) -> str:
    if not rows:
        return "(no rows)"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_cell(r.get(k, "")) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def drawn_since(since: float, plots_dir: Path | None = None) -> list[Path]:
    """The figures (``*.png``) written to ``plots_dir`` (default the bench's) since ``since``
    (``time.time()``), sorted: a bench's own plots, linked from its section."""
    from pr2_assembly.bench import bench_plots

    plots_dir = bench_plots.PLOTS_DIR if plots_dir is None else plots_dir
    return sorted(p for p in plots_dir.glob("*.png") if p.stat().st_mtime >= since)


def write_section(name: str, body: str, path: Path = RESULTS) -> None:
    """Replace (or append) the ``<!-- bench:name -->`` section of RESULTS.md, atomically, under
    ``RESULTS.md.lock``: two benches ending at once would each write the file read before the
    other's section, and one section would be lost."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        text = (
            path.read_text()
            if path.exists()
            else "# Benchmark results\n\nWritten by `rosrun pr2_assembly bench`.\n"
        )
        write_text_atomic(path, _with_section(text, name, body))


def _with_section(text: str, name: str, body: str) -> str:
    """``text`` with its ``name`` section replaced by ``body``, or ``body`` appended."""
    block = f"<!-- bench:{name} -->\n{body.strip()}\n<!-- /bench:{name} -->"
    tag = re.escape(name)  # a name is a regex's text: a variant's "." would match any character
    pattern = re.compile(rf"<!-- bench:{tag} -->.*?<!-- /bench:{tag} -->", re.S)
    if pattern.search(text):
        return pattern.sub(lambda _: block, text)
    return text.rstrip() + "\n\n" + block + "\n"


def _run_task(args):
    from pr2_assembly.bench import bench_task

    return bench_task.run(WORLDS, options=_options(args))


def _run_object(args):
    from pr2_assembly.bench import bench_object

    return bench_object.run(WORLDS, seeds=range(args.seeds), options=_options(args))


def _run_ik(args):
    from pr2_assembly.bench import bench_ik

    result = bench_ik.run_ik_benchmark(n=args.ik_samples, seed=0)
    if not args.no_write:  # raw per-solve times for plots: bench/data/ik_times*.json, ik.db
        bench_ik.write_times(result, DATA, args.variant)
        bench_ik.write_database(result, _options(args))
    return bench_ik.summary_rows(result), bench_ik.format_ik_line(result)


def _run_sim(args):
    from pr2_assembly.bench import bench_sim

    return bench_sim.run(WORLDS / "table", options=_options(args))


def _run_msl(args):
    from pr2_assembly.bench import bench_msl

    return bench_msl.run(range(args.msl_seeds), args.msl_budget, options=_options(args))


def _options(args):
    """Where the runs of a sweep go (``--workers``, ``--scheduler``, ``--out``)."""
    from pr2_assembly.bench import sweep

    command = "rosrun pr2_assembly bench " + " ".join(args.argv)
    out_dir = Path(args.out) if args.out else None
    return sweep.Options(
        args.workers, args.scheduler, out_dir, DATA, command, _machine(), args.partial, args.variant
    )


def _run_all(args):
    from pr2_assembly.bench import bench_all

    names = args.worlds.split(",") if args.worlds else None
    seeds = range(args.seeds)
    return bench_all.run(WORLDS, seeds, args.compare_seeds, names=names, options=_options(args))


def _run_plots(args):
    from pr2_assembly.bench import bench_plots

    paths = bench_plots.draw()
    rows = [{"plot": str(p.relative_to(RESULTS.parent)), "bytes": p.stat().st_size} for p in paths]
    return rows, f"plots: {len(paths)} figures in {bench_plots.PLOTS_DIR.relative_to(RESULTS.parent.parent)}"


def _redraw_plots() -> None:
    """Figures from whatever raw data exists, and the RESULTS.md section that shows them."""
    from pr2_assembly.bench import bench_plots

    paths = bench_plots.draw()
    if paths:
        write_section(
            "plots",
            "## plots\n\nDrawn by `rosrun pr2_assembly bench plots` from `bench/data/*.json` "
            f"(each bench saves its raw runs there). {bench_plots.provenance()} Machine, load and "
            "seeds are those of the bench run that saved the data.\n\n" + bench_plots.markdown(paths),
        )


def _run_kit(args):
    """The furniture kit alone (``kit_*`` worlds, main configuration): a row a model."""
    from pr2_assembly.bench import bench_all

    options = _options(args)
    return bench_all.run(WORLDS, range(args.seeds), 0, prefix="kit_", label="kit", options=options)


def _run_scale(args):
    from pr2_assembly.bench import bench_scale

    sizes = tuple(int(n) for n in args.sizes.split(","))
    return bench_scale.run(sizes, options=_options(args))


def _run_recover(args):
    """Faults injected on purpose, one a run: how many are detected and recovered from."""
    from pr2_assembly.bench import bench_recover

    names = args.worlds.split(",") if args.worlds else None
    return bench_recover.run(WORLDS, seeds=range(args.seeds), names=names, options=_options(args))


def _run_furniture_bench(args):
    """FurnitureBench's eight models: make_task, then the pipeline on each seed."""
    from pr2_assembly.bench import bench_furniture_bench

    return bench_furniture_bench.run(range(args.seeds), scale=args.scale, options=_options(args))


BENCHES = {
    "scale": _run_scale,
    "furniture-bench": _run_furniture_bench,
    "kit": _run_kit,
    "task": _run_task,
    "object": _run_object,
    "ik": _run_ik,
    "sim": _run_sim,
    "msl": _run_msl,
    "all": _run_all,
    "plots": _run_plots,
    "recover": _run_recover,
}
SWEEPS = set(BENCHES) - {"ik", "sim", "plots"}  # the benches whose runs go through run_sweep


def parser() -> argparse.ArgumentParser:
    """The bench command line (``rosrun pr2_assembly bench WHICH [options]``)."""
    parser = argparse.ArgumentParser(prog="bench", description=__doc__)
    parser.add_argument("which", choices=sorted(BENCHES))
    parser.add_argument(
        "--seeds", type=int, default=None, help="seeds per world (object, all, kit: 20; recover: 5)"
    )
    parser.add_argument("--ik-samples", type=int, default=10000)
    parser.add_argument("--worlds", default="", help="all, recover: only these worlds (comma-separated)")
    parser.add_argument("--msl-seeds", type=int, default=10, help="seeds per MSL problem (msl)")
    parser.add_argument("--msl-budget", type=float, default=10.0, help="s per planning call (msl)")
    parser.add_argument(
        "--compare-seeds", type=int, default=5, help="seeds per world of the comparison configurations (all)"
    )
    parser.add_argument("--sizes", default="2,4,8,16,32", help="scale: sizes N (inner shelves; table parts)")
    parser.add_argument("--scale", type=float, default=1.0, help="size factor (furniture-bench)")
    parser.add_argument("--no-write", action="store_true", help="do not update bench/RESULTS.md")
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel worker processes (default: one a core)"
    )
    parser.add_argument(
        "--scheduler", default="", help="Dask scheduler, e.g. tcp://HOST:8786 (runs go to its workers)"
    )
    parser.add_argument(
        "--out",
        default="",
        help="output folder of the runs and of the partial log (default out/bench/<data>)",
    )
    saved = parser.add_mutually_exclusive_group()
    saved.add_argument(
        "--resume",
        action="store_true",
        help="reuse the runs a stopped sweep of the same arguments, code and libraries saved in "
        "bench/data/<bench>[-<worlds>][-<variant>].partial.jsonl (or under --out) and run only the others",
    )
    saved.add_argument(
        "--fresh", action="store_true", help="drop the runs saved there by a stopped sweep and run every run"
    )
    return parser


def _open_partial(args):
    """The sweep's partial log (:mod:`pr2_assembly.bench.partial`) and its one-line note."""
    if args.which not in SWEEPS:
        return None, ""
    # only what the bench computes from: not --workers, --out or an argument it does not read,
    # so a sweep resumed on a cluster, or with --scale given to a bench without scales, reuses
    return PartialLog.open(
        bench_names.partial_path(args, DATA), bench_names.keyed_arguments(args), args.resume, fresh=args.fresh
    )


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command_line = parser()
    args = command_line.parse_args(argv)
    if args.seeds is None:
        args.seeds = default_seeds(args.which)
    if args.workers is not None and args.workers < 1:
        command_line.error(f"--workers: expected at least 1, got {args.workers}")  # one line, exit 2
    bad = bench_names.bad_argument(args)
    if bad:  # before any run or file: a bench of --scale 0 would fail every run and write them
        command_line.error(bad)
    args.argv, args.partial, args.variant = argv, None, variant(args, command_line)
    doing = "hashing the code and opening the partial log"
    try:
        args.partial, note = _open_partial(args)
        if note:
            print(f"bench: {note}", file=sys.stderr)
        doing = f"running bench {args.which} (outside its sweeps: its data, database or plots)"
        started, load_before, since = time.perf_counter(), os.getloadavg()[0], time.time()
        rows, last_line = BENCHES[args.which](args)
        doing = "writing its tables, RESULTS.md and plots"
        _report(args, rows, last_line, time.perf_counter() - started, load_before, since)
        if args.partial is not None:  # every run is in the bench's own data now
            args.partial.remove()
    except PartialLogError as error:  # the saved runs stay, for a rerun of their sweep
        print(f"bench: {error}", file=sys.stderr)
        return 2
    except stopping.Stopped as stop:  # its line: how many runs are saved, how to resume
        print(f"bench: {stop}", file=sys.stderr)
        return 128 + stop.signum
    except KeyboardInterrupt:
        print(f"bench: interrupted while {doing}; {_kept(args)}", file=sys.stderr)
        return 128 + signal.SIGINT
    finally:
        if args.partial is not None:
            args.partial.close()
    return 0


def _kept(args) -> str:
    """What an interrupted bench leaves: its partial log, kept, or nothing."""
    if args.partial is None:
        return "no partial log was opened (a saved one is untouched)"
    return (
        f"{args.partial.path} is kept with its {args.partial.runs_in_file()} runs: the same "
        "command with --resume reuses them"
    )


def _report(args, rows: list[dict], last_line: str, elapsed: float, load_before: float, since: float):
    """Print the table and the last line; unless ``--no-write``, the RESULTS.md section and the plots."""
    table = _table(rows)
    print(table)
    print(last_line)
    if args.no_write:
        return
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = ", ".join(filter(None, (",".join(bench_names.sorted_worlds(args)), args.variant)))
    title = f"{args.which} ({title})" if title else args.which
    body = (
        f"## {title}\n\n{stamp}; {_machine()}; `rosrun pr2_assembly bench {' '.join(args.argv)}` "
        f"took {elapsed:.0f} s{_resumed(args.partial)}; {_load(load_before)}.\n\n{table}\n\n```\n"
        f"{last_line}\n```"
    )
    drawn = [p for p in drawn_since(since) if its_own(p.stem, args)] if args.which != "plots" else []
    if drawn:
        from pr2_assembly.bench import bench_plots

        body += f"\n\n{bench_plots.markdown(drawn)}"
    if args.which != "plots":
        write_section(bench_names.section(args), body)
    _redraw_plots()


def _resumed(partial) -> str:
    """`` (resumed: N runs reused ...)`` when the sweep reused runs of a stopped one."""
    if partial is None or not partial.reused_runs:
        return ""
    return f" (resumed: {partial.reused_runs} runs reused from a stopped sweep)"
