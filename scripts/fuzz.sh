#!/usr/bin/env bash
# libFuzzer runs of the fuzz targets in tests/fuzz (tests/fuzz/README.md): configures build-fuzz with clang
# (only core/, api/ and the router's part of server/ are compiled, instrumented with
# -fsanitize=fuzzer,address,undefined), builds the four targets, runs each for SECONDS from its
# committed seed corpus (tests/fuzz/corpus/<target>, read-only; new inputs go to
# build-fuzz/corpus/<target>; inputs that once crashed, kept in tests/fuzz/regressions/<target>,
# run first too) and prints executions and crashes per target.
#
#   scripts/fuzz.sh [SECONDS]   seconds per target; default 600 (the documented long run,
#                               40 minutes in all); the CI test command runs `scripts/fuzz.sh 5`.
# Exit status 1 when any target found a crash, leak, timeout or out-of-memory input; the input is
# kept in build-fuzz/artifacts/<target>/<run>/ (reproduce: build-fuzz/fuzz_<target> <file>).
# Environment: SHIPTWIN_FUZZ_BUILD (build dir, default build-fuzz), SHIPTWIN_FUZZ_TARGETS
# (default "http_request client_op snapshot measurements").
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
[[ $secs =~ ^[0-9]+$ && $secs -gt 0 ]] || { echo "usage: scripts/fuzz.sh [SECONDS > 0]" >&2; exit 2; }
build=${SHIPTWIN_FUZZ_BUILD:-build-fuzz}
targets=${SHIPTWIN_FUZZ_TARGETS:-http_request client_op snapshot measurements}

if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ not found (Debian: apt-get install clang libclang-rt-14-dev libomp-14-dev)" >&2
  exit 1
fi
# A build dir configured with another compiler cannot be switched: start it afresh.
if [[ -f $build/CMakeCache.txt ]] && ! grep -q '^CMAKE_CXX_COMPILER:.*clang' "$build/CMakeCache.txt"; then
  rm -rf "$build"
fi
CC=clang CXX=clang++ cmake -S tests/fuzz -B "$build" >/dev/null
cmake --build "$build" -j2 --target $(printf 'fuzz_%s ' $targets) >/dev/null

declare -A max_len=([http_request]=80000 [client_op]=20000 [snapshot]=131072 [measurements]=20000)
status=0
printf '%-14s %12s %10s %8s  %s\n' target executions exec/s crashes "new corpus"
for t in $targets; do
  work=$build/corpus/$t
  art=$build/artifacts/$t/$(date +%Y%m%d-%H%M%S)
  log=$build/fuzz_$t.log
  mkdir -p "$work" "$art"
  rc=0
  "$build/fuzz_$t" -max_total_time="$secs" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
    -max_len="${max_len[$t]}" -dict="tests/fuzz/$t.dict" -artifact_prefix="$art/" \
    "$work" "tests/fuzz/corpus/$t" $(ls -d "tests/fuzz/regressions/$t" 2>/dev/null) >"$log" 2>&1 ||
    rc=$?
  execs=$(grep -oE 'stat::number_of_executed_units: [0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  rate=$(grep -oE 'stat::average_exec_per_sec: +[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  found=$(find "$art" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
    -o -name 'oom-*' \) | wc -l)
  if [[ $rc -ne 0 && $found -eq 0 ]]; then found=1; fi
  printf '%-14s %12s %10s %8s  %s\n' "$t" "$execs" "$rate" "$found" "$(ls "$work" | wc -l) files"
  if [[ $found -ne 0 ]]; then
    status=1
    echo "  $t: see $log and $art/" >&2
    grep -E 'ERROR|SUMMARY|fuzz_[a-z_]+:' "$log" | head -5 >&2 || true
  fi
done
exit $status
