"""pytest plugin: each test file's CPU seconds, the table run_tests.sh deals its shards by.

    PYTHONPATH=tools:$PYTHONPATH python -m pytest test/unit -q -p no:cacheprovider -p unit_durations

rewrites ``test/unit/durations.tsv`` (``UNIT_DURATIONS`` overrides), so run it on all of
test/unit: one ``file<TAB>seconds`` row a file, its setup, call and teardown CPU time (this
process and the children it waited for), or an eighth of the wall time where that is more (a file
whose worker processes are not its children). CPU time, not wall time, so a run on a loaded
machine still weighs the files as a quiet one would.
"""

from __future__ import annotations

import os
import time
from collections import defaultdict
from pathlib import Path

import pytest

LOAD_FACTOR = 8.0  # wall/CPU above which a file ran uncounted children (2 cores, load up to 16)
_cpu: dict[str, float] = defaultdict(float)
_wall: dict[str, float] = defaultdict(float)


def _cpu_now() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    wall, cpu = time.perf_counter(), _cpu_now()
    yield
    name = item.nodeid.split("::")[0]
    _wall[name] += time.perf_counter() - wall
    _cpu[name] += _cpu_now() - cpu


def pytest_sessionfinish(session):
    out = Path(os.environ.get("UNIT_DURATIONS", "test/unit/durations.tsv"))
    rows = [f"{name}\t{max(_cpu[name], _wall[name] / LOAD_FACTOR):.1f}\n" for name in sorted(_cpu)]
    out.write_text("".join(rows))
