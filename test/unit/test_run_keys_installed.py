"""A sweep's code digest comes from the package that runs, wherever it is (issue 28).

The package is copied out of the checkout and imported from there, in a subprocess whose
PYTHONPATH holds only the copy and whose environment names no ROS package: the layout of a
``pip install`` or of a package imported from elsewhere, where rospkg finds no ``pr2_assembly``
and there is no source tree or ``urdf/`` beside it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from pr2_assembly.bench import run_keys

KEY = """
import json
from pr2_assembly.bench import partial, run_keys
log, _note = partial.PartialLog.open(partial.Path("fake.partial.jsonl"), {"which": "fake"}, False)
log.close()
print(json.dumps({"file": run_keys.__file__, "folders": [str(f) for f in run_keys.package_folders()],
                  "robot": run_keys.robot_folder() and str(run_keys.robot_folder()),
                  "digest": run_keys.code_digest(), "header": open("fake.partial.jsonl").readline()}))
"""


def _installed_key(site, cwd) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "CMAKE_PREFIX"))}
    env["PYTHONPATH"] = str(site)
    done = subprocess.run(
        [sys.executable, "-c", KEY], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_code_digest_of_a_copied_package_is_its_own_files(tmp_path):
    checkout = Path(run_keys.__file__).resolve().parents[1]  # src/pr2_assembly
    site = tmp_path / "site-packages"
    shutil.copytree(checkout, site / "pr2_assembly", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "run").mkdir()
    key = _installed_key(site, tmp_path / "run")
    assert key["file"] == str(site / "pr2_assembly" / "bench" / "run_keys.py")  # the copy ran
    assert key["folders"] == [str(site / "pr2_assembly")] and key["robot"] is None
    # the same files at another path: the same digest as the checkout's sources, no robot model
    assert key["digest"] == run_keys.code_digest((checkout, None))
    assert json.loads(key["header"])["code"] == key["digest"]  # the partial log opens there
    with open(site / "pr2_assembly" / "bench" / "sweep.py", "a") as edited:
        edited.write("# edited\n")
    assert _installed_key(site, tmp_path / "run")["digest"] != key["digest"]


def test_the_digest_ignores_caches_and_knows_a_missing_robot_model(tmp_path):
    package = tmp_path / "pr2_assembly"
    (package / "bench" / "__pycache__").mkdir(parents=True)
    (package / "bench" / "sweep.py").write_text("x = 1\n")
    before = run_keys.code_digest((package,))
    (package / "bench" / "__pycache__" / "sweep.cpython-311.pyc").write_bytes(b"\0cache")
    assert run_keys.code_digest((package,)) == before
    assert run_keys.code_digest((package, None)) != before  # no robot model is part of the key
