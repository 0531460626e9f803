#!/usr/bin/env bash
# The whole suite: ruff, pytest unit tests (no ROS master), rostest graphs.
# Usage: run_tests.sh [all|unit|rostest|shards]. Ends with one line "suite: N passed, N failed".
# UNIT_JOBS=N: the unit tests in N pytest processes (default 2; 1 runs them as one).
# shards: print each unit shard's predicted CPU seconds and files (the balance), run nothing.
# In "all" the rostest graphs run one after another beside the unit shards (~2.5 min of wall time
# alone, spent partly waiting on their nodes: 170 CPU s in 444 s at a load of 15), so their wall
# time is not added to the shards'; ROSTEST_SERIAL=1 runs them after the unit tests instead.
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
# its module fixtures are built once. Prints one shard a line (with $2 = 1, its seconds first).
shards() {
  for f in test/unit/test_*.py; do echo "$f"; done |
    awk -v table=test/unit/durations.tsv 'BEGIN { while ((getline row < table) > 0) { split(row, c, "\t"); s[c[1]] = c[2] } }
      { printf "%.1f %s\n", ($0 in s) ? s[$0] : 5, $0 }' |
    sort -k1,1nr -k2,2 |
    awk -v n="$1" -v sums="${2:-0}" '{ m = 1; for (j = 2; j <= n; j++) if (load[j] < load[m]) m = j; load[m] += $1; line[m] = line[m] " " $2 }
      END { for (j = 1; j <= n; j++) if (line[j] != "") print (sums ? sprintf("%.0f ", load[j]) : "") substr(line[j], 2) }'
}

# Rostest graph $1 (an index into graphs), its output in $log.rt.$1 ("rostest failed" added
# when rostest exits non-zero); report_graph prints and counts it.
graphs=(test/rostest/*.test)
run_graph() {
  rostest --text pr2_assembly "$(basename "${graphs[$1]}")" >"$log.rt.$1" 2>&1 || echo "rostest failed" >>"$log.rt.$1"
}
report_graph() {
  local tests bad
  echo "== rostest ${graphs[$1]}"
  tee "$log" <"$log.rt.$1"
  grep -q "^rostest failed" "$log" && status=1
  tests=$(grep -oE "\* TESTS: [0-9]+" "$log" | grep -oE "[0-9]+$" | tail -1)
  bad=$(grep -oE "\* (ERRORS|FAILURES): [0-9]+" "$log" | awk '{s += $NF} END {print s + 0}')
  if [ -z "$tests" ] || ! grep -q "RESULT: SUCCESS" "$log"; then status=1; bad=$((bad > 0 ? bad : 1)); tests=${tests:-0}; fi
  passed=$((passed + tests - bad)) failed=$((failed + bad))
  rm -f "$log.rt.$1"
}

if [ "$what" = shards ]; then
  shards "${UNIT_JOBS:-2}" 1 | awk '{ print "shard " NR ": " $1 " s, " NF - 1 " files" }'
  rm -f "$log"
  exit 0
fi

if [ "$what" = all ] || [ "$what" = unit ]; then
  echo "== ruff"
  if ruff check src scripts test; then passed=$((passed + 1)); else failed=$((failed + 1)); status=1; fi
  jobs=${UNIT_JOBS:-2}
  [ "$jobs" -ge 1 ] 2>/dev/null || jobs=1  # a count, at least one
  k=0 pids=()
  if [ "$what" = all ] && [ "${ROSTEST_SERIAL:-0}" != 1 ]; then
    echo "== rostest graphs (${#graphs[@]}, beside the unit tests; reported after them)"
    (for ((j = 0; j < ${#graphs[@]}; j++)); do run_graph "$j"; done) &
    pids+=($!)
    beside=1
  fi
  echo "== pytest test/unit ($jobs processes)"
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
  for ((j = 1; j <= k; j++)); do  # the shards' logs are $log.1 .. $log.k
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
  for ((j = 0; j < ${#graphs[@]}; j++)); do
    [ -n "${beside:-}" ] || run_graph "$j"  # else it ran beside the unit shards
    report_graph "$j"
  done
fi
rm -f "$log"
[ "$failed" -gt 0 ] && status=1
echo "suite: $passed passed, $failed failed"
exit $status
