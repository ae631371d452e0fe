#!/usr/bin/env bash
# The CI test suite (README Quick start, command 2; .ci/run calls exactly this):
#   1. installs what is missing (Debian packages, npm packages from package-lock.json),
#   2. checks formatting (clang-format), runs the dashboard's unit tests (node --test, no build),
#   3. Release build (build/release): every test — unit, integration, probes, e2e, deploy checks,
#   4. libFuzzer smoke run of every fuzz target (a few seconds each; clang),
#   5. ASan+UBSan build (build/asan-ubsan): every test again,
#   6. TSan build (build/tsan): the server's unit, integration and probe tests (label `server`).
# `scripts/test.sh --quick` stops after step 3 (for a fast local loop); `--no-sanitizers` after 4.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0 sanitizers=1
for arg in "$@"; do
  case $arg in
    --quick) quick=1 ;;
    --no-sanitizers) sanitizers=0 ;;
    --sanitizers) sanitizers=1 ;; # the default; kept so older command lines work
    *) echo "usage: scripts/test.sh [--quick] [--no-sanitizers]" >&2; exit 2 ;;
  esac
done

step() { printf '\n=== %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "dependencies"
scripts/install-deps.sh test
if [[ ! -f node_modules/uplot/dist/uPlot.iife.min.js || ! -d node_modules/playwright-core ]]; then
  npm ci --no-audit --no-fund
fi

step "format"
scripts/check-format.sh

step "dashboard unit tests (node --test)"
node --test tests/web/unit/*.test.mjs

step "release build and tests"
cmake --preset release >/dev/null
cmake --build --preset release
ctest --preset release --timeout 900
((quick)) && exit 0

if [[ -x scripts/fuzz.sh ]]; then
  step "fuzz smoke (libFuzzer, 5 s per target)"
  scripts/fuzz.sh 5
fi

((sanitizers)) || { step "done"; exit 0; }

step "ASan+UBSan build and tests"
cmake --preset asan-ubsan >/dev/null
cmake --build --preset asan-ubsan
ctest --preset asan-ubsan --timeout 1800

step "TSan build and server tests"
cmake --preset tsan >/dev/null
cmake --build --preset tsan --target shiptwin-server server_tests server_wake_tests server_fault_tests
ctest --preset tsan -L server --timeout 1800
step "done"
