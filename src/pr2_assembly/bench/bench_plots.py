"""Figures of the benchmarks, drawn from their raw data (:mod:`bench_data`) into ``bench/plots/``.

``rosrun pr2_assembly bench plots`` redraws all of them; each bench redraws its own after a run.
A figure whose data file is missing is skipped (and said so), never drawn from made-up numbers.
"""

from __future__ import annotations

import logging
import os
import statistics
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

from pr2_assembly.bench import bench_data
from pr2_assembly.model import PACKAGE_ROOT

_LOG = logging.getLogger(__name__)

PLOTS_DIR = PACKAGE_ROOT / "bench" / "plots"
STAGES = ("task", "object", "arm", "sim")
MAIN_CONFIG = ("verified", "RRTConnect")
IK_SOLVERS = (("closed_form", "closed form (this package)"), ("kdl", "KDL NR_JL"), ("ikfast", "IKFast"))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    """Write the figure to ``path`` atomically: a bench drawing it while another bench links or
    redraws it never leaves a half-written PNG."""
    path.parent.mkdir(parents=True, exist_ok=True)
    # not *.png: a bench listing the figures (cli.bench.drawn_since) never sees one half-drawn
    handle, staging = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(handle, 0o644)  # mkstemp's 0600 would stay on the figure
        with os.fdopen(handle, "wb") as out:
            fig.savefig(out, format="png", dpi=110, bbox_inches="tight")
        os.replace(staging, path)
    except BaseException:
        Path(staging).unlink(missing_ok=True)
        raise
    finally:
        _pyplot().close(fig)
    return path


def plot_all(data: dict, path: Path) -> Path:
    """Success rate and median per-stage time (s) per world, main configuration of ``bench all``."""
    plt = _pyplot()
    runs = [r for r in data["runs"] if (r["method"], r["planner"]) == MAIN_CONFIG]
    worlds = sorted({r["world"] for r in runs})
    by_world = {w: [r for r in runs if r["world"] == w] for w in worlds}
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.2))
    rates = [100.0 * statistics.mean(bool(r["success"]) for r in by_world[w]) for w in worlds]
    bars = left.bar(worlds, rates, color="#4c78a8")
    for bar, w in zip(bars, worlds):
        ok = sum(bool(r["success"]) for r in by_world[w])
        left.text(
            bar.get_x() + bar.get_width() / 2, bar.get_height() + 1, f"{ok}/{len(by_world[w])}", ha="center"
        )
    left.set(ylim=(0, 110), ylabel="success (%)", title="bench all: success per world")
    bottom = np.zeros(len(worlds))
    for stage in STAGES:
        medians = np.array(
            [statistics.median(r.get(f"{stage}_s") or 0.0 for r in by_world[w]) for w in worlds]
        )
        right.bar(worlds, medians, bottom=bottom, label=stage)
        bottom += medians
    right.set(ylabel="median time (s)", title="bench all: median time per stage")
    right.legend()
    for ax in (left, right):
        ax.tick_params(axis="x", rotation=20)
    return _save(fig, path)


def plot_ik(data: dict, path: Path) -> Path:
    """Distributions of IK solve times (ms CPU, log scale) for the solvers in ``ik_times.json``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for key, label in IK_SOLVERS:
        times = np.asarray([t for t in data.get(key) or [] if t is not None and t > 0], dtype=float)
        if times.size == 0:
            continue
        bins = np.logspace(np.log10(times.min()), np.log10(times.max()), 80)
        ax.hist(
            times, bins=bins, histtype="step", linewidth=1.6, label=f"{label}: mean {times.mean():.3f} ms"
        )
    ax.set(xscale="log", xlabel="solve time (ms, CPU)", ylabel="solves", title="bench ik: time per solve")
    ax.legend()
    return _save(fig, path)


def plot_object(data: dict, path: Path) -> Path:
    """Whole-world object planning time (s) against the number of parts, one dot a run."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    groups = defaultdict(list)
    for plan in data["plans"]:
        groups[plan["planner"]].append(plan)
    rng = np.random.default_rng(0)  # sideways jitter only, so that dots of one world do not hide each other
    for planner, plans in sorted(groups.items()):
        parts = np.array([p["parts"] for p in plans], dtype=float)
        times = np.array([p["planning_time_s"] for p in plans], dtype=float)
        ok = np.array([bool(p["success"]) for p in plans])
        x = parts + rng.uniform(-0.15, 0.15, parts.size)
        ax.scatter(x[ok], times[ok], s=14, alpha=0.7, label=f"{planner}")
        if (~ok).any():
            ax.scatter(x[~ok], times[~ok], s=24, marker="x", color="red", label=f"{planner} (failed)")
    ax.set(
        xlabel="parts the world moves (steps)",
        ylabel="object planning time (s)",
        title="bench object: time vs parts",
    )
    ax.legend()
    return _save(fig, path)


SCALE_STAGES = ("make_task", "task", "base", "object", "arm")


def plot_scale(data: dict, path: Path) -> Path:
    """Seconds of each planning stage against the parts (log-log), a line style a kind of
    assembly (``bench scale``: shelves, tables); a red x where make_task gave up."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    colours = dict(zip(SCALE_STAGES, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    every = sorted({r["parts"] for r in data["runs"]})
    for kind, style in (("shelf", "-"), ("table", ":")):
        runs = sorted((r for r in data["runs"] if r.get("kind", "shelf") == kind), key=lambda r: r["parts"])
        parts = np.array([r["parts"] for r in runs], dtype=float)
        for stage in SCALE_STAGES:
            seconds = np.array([r.get(f"{stage}_s") or np.nan for r in runs], dtype=float)
            if np.isfinite(seconds).any():
                ax.plot(parts, seconds, style, marker="o", color=colours[stage], label=f"{kind} {stage}")
        failed = np.array([r.get("message", "").startswith("make_task") for r in runs], dtype=bool)
        if failed.any():  # the time make_task took to give up: a user waited that long too
            seconds = np.array([r.get("make_task_s") or np.nan for r in runs], dtype=float)
            ax.scatter(parts[failed], seconds[failed], marker="x", s=80, color="red", zorder=3)
    if every:  # slope 1 through the first point: what linear growth would look like
        first = min(data["runs"], key=lambda r: r["parts"])
        total = sum(first.get(f"{s}_s") or 0.0 for s in SCALE_STAGES)
        ax.plot(every, [total * p / every[0] for p in every], "k--", linewidth=1, label="linear")
    ax.set(xscale="log", yscale="log", xlabel="parts", ylabel="seconds")
    ax.set_xticks(every, [str(p) for p in every], minor=False)  # after the log scale, which resets them
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.set_title("bench scale: stage time vs parts (one attempt, seed 0; x: make_task gave up)")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


PLOTS = {
    "all": ("all_success_and_stages.png", plot_all),
    "scale": ("scale_stage_time_vs_parts.png", plot_scale),
    "ik_times": ("ik_times.png", plot_ik),
    "object": ("object_time_vs_parts.png", plot_object),
}


def draw(names=tuple(PLOTS), data_dir: Path = bench_data.DATA_DIR, plots_dir: Path = PLOTS_DIR) -> list[Path]:
    """Draw the figures of the data sets ``names`` that exist; returns the PNGs written."""
    written = []
    for name in names:
        data = bench_data.load(name, data_dir)
        if data is None:
            _LOG.warning("no %s/%s.json yet: its plot is skipped", data_dir, name)
            continue
        filename, plot = PLOTS[name]
        written.append(plot(data, Path(plots_dir) / filename))
    return written


def provenance(data_dir: Path = bench_data.DATA_DIR) -> str:
    """One line naming how much data each figure is drawn from."""
    counts = []
    for name, key in (("all", "runs"), ("object", "plans")):
        data = bench_data.load(name, data_dir)
        if data is not None:
            counts.append(f"`{name}.json` {len(data[key])} {key}")
    times = bench_data.load("ik_times", data_dir)
    if times is not None:
        counts.append(f"`ik_times.json` {max(len(v) for v in times.values())} solves a solver")
    return "Data: " + ", ".join(counts) + "." if counts else "No data yet."


def markdown(paths: list[Path], results_dir: Path = PACKAGE_ROOT / "bench") -> str:
    """Links (markdown images) to the figures, relative to RESULTS.md."""
    return "\n\n".join(f"![{p.stem}]({p.relative_to(results_dir)})" for p in paths)
