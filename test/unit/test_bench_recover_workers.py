"""``bench recover --workers N``: the runs of every world x seed x fault kind go through the
sweep's worker processes and come back in job order, counted as one after another would."""

from __future__ import annotations

from pathlib import Path

import pytest

from pr2_assembly.bench import bench_recover, sweep


def _fake_run(folder: Path, seed: int, kind: str) -> dict:
    """A run whose fault is detected, recovered on even seeds, and named by its job."""
    return {
        "world": Path(folder).name,
        "seed": seed,
        "fault": f"{kind}@1",
        "kind": kind,
        "applied": True,
        "detected": True,
        "events": ["dropped"],
        "recovered": seed % 2 == 0,
        "success": seed % 2 == 0,
        "replanned_s": [1.0 + seed],
        "outcome": "replanned",
        "message": "",
        "cpu_s": 0.0,
    }


@pytest.mark.parametrize("workers", [1, 2])
def test_runs_on_workers_come_back_in_job_order(tmp_path, monkeypatch, workers):
    for name in ("w_a", "w_b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "task.yaml").write_text("name: x\n")
    saved = {}
    monkeypatch.setattr(bench_recover, "run_one", _fake_run)
    monkeypatch.setattr(
        bench_recover.bench_data, "save", lambda label, data, _dir: saved.update({label: data})
    )
    monkeypatch.setattr(bench_recover, "plot", lambda rows, path: path)
    monkeypatch.setattr(bench_recover.bench_data, "DATA_DIR", tmp_path)
    databases = {}  # the OMPL database is tested in test_bench_recover_db; none in the repo here
    monkeypatch.setattr(bench_recover, "to_database", lambda runs, label, _o: databases.update({label: runs}))
    rows, line = bench_recover.run(
        tmp_path, seeds=range(2), names=["w_a", "w_b"], options=sweep.Options(workers)
    )
    assert not list(tmp_path.glob("*.partial.jsonl"))  # a finished sweep leaves no partial log
    (data,) = saved.values()
    order = [(r["world"], r["seed"], r["kind"]) for r in data["runs"]]
    assert order == [(w, s, k) for w in ("w_a", "w_b") for s in range(2) for k in bench_recover.KINDS]
    assert list(databases.values()) == [data["runs"]]
    assert rows[-1]["faults"] == 16 and rows[-1]["recovered"] == 8
    assert line.startswith("recover: faults=16 detected=16 recovered=8 rate=8/16")


def _stopping_run(folder: Path, seed: int, kind: str) -> dict:
    """:func:`_fake_run`, stopped (Ctrl-C) at its second seed's first world."""
    if seed == 1:
        raise KeyboardInterrupt
    return _fake_run(folder, seed, kind)


def test_each_finished_run_is_logged_at_once_so_a_stopped_sweep_still_counts(tmp_path, monkeypatch):
    from pr2_assembly.bench.partial import PartialLog, read_records

    for name in ("w_a", "w_b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "task.yaml").write_text(f"name: {name}\n")
    monkeypatch.setattr(bench_recover, "run_one", _stopping_run)
    partial, _ = PartialLog.open(tmp_path / "recover-w_a-w_b.partial.jsonl", {"seeds": 2}, resume=False)
    with pytest.raises(KeyboardInterrupt):
        bench_recover.run(
            tmp_path, seeds=range(2), names=["w_a", "w_b"], options=sweep.Options(1, partial=partial)
        )
    records, _ = read_records(partial.path)
    lines = [r["result"] for r in records[1:]]  # seed by seed: every world at seed 0
    assert [(r["world"], r["seed"], r["kind"]) for r in lines] == [
        (w, 0, k) for w in ("w_a", "w_b") for k in bench_recover.KINDS
    ]
    assert bench_recover._row("all", lines)["rate"] == "8/8"
