"""The front-door fuzzer (``fuzz_front_door.py``, 2,000 derandomized examples) in a child limited
to 1 GiB of address space: a blow-up there is a MemoryError, a failure, not a swapped machine."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

GIB = 1 << 30
HERE = Path(__file__).resolve().parent


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (GIB, GIB))


def test_the_front_door_fuzzer_finds_nothing_within_1_gib():
    env = dict(os.environ, HYPOTHESIS_PROFILE="ci")
    command = [
        sys.executable,
        "-m",
        "pytest",
        str(HERE / "fuzz_front_door.py"),
        "-q",
        "-p",
        "no:cacheprovider",
    ]
    run = subprocess.run(
        command,
        cwd=HERE.parents[1],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=_limit_memory,
    )
    assert run.returncode == 0, run.stdout[-6000:] + run.stderr[-2000:]
    assert "4 passed" in run.stdout, run.stdout[-2000:]
