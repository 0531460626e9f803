#!/usr/bin/env bash
# The whole suite: ruff, pytest unit tests (no ROS master), rostest graphs.
# Usage: run_tests.sh [all|unit|rostest]. Ends with one line "suite: N passed, N failed".
# UNIT_JOBS=N: the unit tests in N pytest processes (default 2; 1 runs them as one).
set -o pipefail  # no -u: the catkin setup scripts read unset variables
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
# shellcheck disable=SC1091
source env.sh
what=${1:-all}
log=$(mktemp)
passed=0 failed=0 status=0
count() { grep -oE "[0-9]+ $1" "$log" | tail -1 | cut -d' ' -f1; }
# The unit files in $1 shards for as many pytest processes (the machine has two cores, and one
# pytest uses one), longest first onto the least loaded shard, by each file's CPU seconds in
# test/unit/durations.tsv (a file not in it counts 5 s). A file stays whole in one process, so
# its module fixtures are built once. Prints one shard a line.
shards() {
  for f in test/unit/test_*.py; do echo "$f"; done |
    awk -v table=test/unit/durations.tsv 'BEGIN { while ((getline row < table) > 0) { split(row, c, "\t"); s[c[1]] = c[2] } }
      { printf "%.1f %s\n", ($0 in s) ? s[$0] : 5, $0 }' |
    sort -k1,1nr -k2,2 |
    awk -v n="$1" '{ m = 1; for (j = 2; j <= n; j++) if (load[j] < load[m]) m = j; load[m] += $1; line[m] = line[m] " " $2 }
      END { for (j = 1; j <= n; j++) if (line[j] != "") print substr(line[j], 2) }'
}

if [ "$what" = all ] || [ "$what" = unit ]; then
  echo "== ruff"
  if ruff check src scripts test; then passed=$((passed + 1)); else failed=$((failed + 1)); status=1; fi
  jobs=${UNIT_JOBS:-2}
  [ "$jobs" -ge 1 ] 2>/dev/null || jobs=1  # a count, at least one
  echo "== pytest test/unit ($jobs processes)"
  k=0 pids=()
  while read -r -a files; do  # one shard a line, each its own pytest process
    k=$((k + 1))
    # one BLAS thread a process when several share the cores (as bench/sweep.py's workers)
    (if [ "$jobs" -gt 1 ]; then export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1; fi
      python -m pytest "${files[@]}" -q -p no:cacheprovider >"$log.$k" 2>&1 || echo "shard failed" >>"$log.$k") &
    pids+=($!)
  done < <(shards "$jobs")
  # background jobs of a script ignore SIGINT: pass a Ctrl-C or a kill on to the shards (their
  # pytest first: a killed subshell's child would be orphaned)
  trap 'pkill -TERM -P "$(IFS=,; echo "${pids[*]}")"; kill -TERM "${pids[@]}"; rm -f "$log" "$log".*; exit 130' INT TERM
  wait "${pids[@]}"
  trap - INT TERM
  for ((j = 1; j <= k; j++)); do
    echo "-- unit shard $j/$k"
    tee "$log" <"$log.$j"
    passed=$((passed + $(count passed || echo 0))) failed=$((failed + $(count failed || echo 0) + $(count error || echo 0)))
    if grep -q "^shard failed" "$log"; then  # a shard that stopped before its summary counts once
      status=1
      [ -n "$(count failed)$(count error)" ] || failed=$((failed + 1))
    fi
    rm -f "$log.$j"
  done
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
