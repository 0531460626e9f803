#!/usr/bin/env bash
# The whole suite: ruff, pytest unit tests (no ROS master), rostest graphs. Usage: run_tests.sh [all|unit|rostest]
set -o pipefail  # no -u: the catkin setup scripts read unset variables
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
# shellcheck disable=SC1091
source env.sh
what=${1:-all}
status=0
if [ "$what" = all ] || [ "$what" = unit ]; then
  echo "== ruff"
  ruff check src scripts test || status=1
  echo "== pytest test/unit"
  python -m pytest test/unit -q -p no:cacheprovider || status=1
fi
if [ "$what" = all ] || [ "$what" = rostest ]; then
  for t in test/rostest/*.test; do
    echo "== rostest $t"
    rostest --text pr2_assembly "$(basename "$t")" || status=1
  done
fi
exit $status
