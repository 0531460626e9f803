#!/usr/bin/env bash
# The whole suite: ruff, pytest unit tests (no ROS master), rostest graphs.
# Usage: run_tests.sh [all|unit|rostest]. Ends with one line "suite: N passed, N failed".
set -o pipefail  # no -u: the catkin setup scripts read unset variables
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
# shellcheck disable=SC1091
source env.sh
what=${1:-all}
log=$(mktemp)
passed=0 failed=0 status=0
count() { grep -oE "[0-9]+ $1" "$log" | tail -1 | cut -d' ' -f1; }

if [ "$what" = all ] || [ "$what" = unit ]; then
  echo "== ruff"
  if ruff check src scripts test; then passed=$((passed + 1)); else failed=$((failed + 1)); status=1; fi
  echo "== pytest test/unit"
  python -m pytest test/unit -q -p no:cacheprovider 2>&1 | tee "$log" || status=1
  passed=$((passed + $(count passed || echo 0))) failed=$((failed + $(count failed || echo 0) + $(count error || echo 0)))
fi
if [ "$what" = all ] || [ "$what" = rostest ]; then
  for t in test/rostest/*.test; do
    echo "== rostest $t"
    if rostest --text pr2_assembly "$(basename "$t")" 2>&1 | tee "$log"; then :; else status=1; fi
    tests=$(grep -oE "\* TESTS: [0-9]+" "$log" | grep -oE "[0-9]+$" | tail -1)
    bad=$(grep -oE "\* (ERRORS|FAILURES): [0-9]+" "$log" | awk '{s += $NF} END {print s + 0}')
    if [ -z "$tests" ] || ! grep -q "RESULT: SUCCESS" "$log"; then status=1; bad=$((bad > 0 ? bad : 1)); tests=${tests:-0}; fi
    passed=$((passed + tests - bad)) failed=$((failed + bad))
  done
fi
rm -f "$log"
[ "$failed" -gt 0 ] && status=1
echo "suite: $passed passed, $failed failed"
exit $status
