#!/usr/bin/env bash
# Fetch the pinned FurnitureBench wheel (PyPI furniture-bench==0.1, MIT) with pip, check its
# sha256, and extract only what the importer reads: the part meshes, the part URDFs (part -> mesh),
# the model files with the assembled poses, config.py (part -> URDF) and utils/pose.py (get_mat).
# Idempotent: a stamp holding the wheel's sha256 skips everything when the files are in place.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
version=0.1
sha256=22548e226db880dec3dc4993fbcc40b3bbd81357b2f725d53f2c689ff32df0fc
cache=${PR2_ASSEMBLY_FURNITURE_BENCH:-${XDG_CACHE_HOME:-$HOME/.cache}/pr2_assembly/furniture_bench-$version}
stamp="$cache/files/.stamp"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sha256" ]; then
  exit 0
fi
echo "setup: fetching furniture-bench==$version (meshes and assembled poses, 25.6 MB) ..."
mkdir -p "$cache/wheel"
wheel="$cache/wheel/furniture_bench-$version-py3-none-any.whl"
if [ ! -f "$wheel" ] || ! echo "$sha256  $wheel" | sha256sum -c --status; then
  "$repo/.venv/bin/pip" download -q --disable-pip-version-check --no-deps "furniture-bench==$version" -d "$cache/wheel"
fi
echo "$sha256  $wheel" | sha256sum -c --status || { echo "setup: $wheel: sha256 mismatch" >&2; exit 1; }
rm -rf "$cache/files.tmp"
"$repo/.venv/bin/python" - "$wheel" "$cache/files.tmp" <<'PY'
import re, sys, zipfile
keep = re.compile(
    r"furniture_bench/(assets/furniture/mesh/[a-z_]+/[^/]+\.obj|assets/furniture/urdf/.+\.urdf"
    r"|furniture/[a-z_]+\.py|config\.py|utils/pose\.py)$"
)
with zipfile.ZipFile(sys.argv[1]) as wheel:
    wheel.extractall(sys.argv[2], [n for n in wheel.namelist() if keep.match(n)])
PY
rm -rf "$cache/files"
mv "$cache/files.tmp" "$cache/files"
echo "$sha256" > "$stamp"
