#!/usr/bin/env bash
# The CI test suite (README Quick start, command 2; .ci/run calls exactly this):
#   1. installs what is missing (Debian packages, npm packages from package-lock.json),
#   2. checks formatting (clang-format), runs the dashboard's unit tests (node --test, no build),
#   3. Release build (build/release): every test — unit, integration, probes, e2e, deploy checks,
#   4. libFuzzer smoke run of every fuzz target (a few seconds each; clang),
#   5. ASan+UBSan build (build/asan-ubsan): every test again,
#   6. TSan build (build/tsan): the server's unit, integration and probe tests (label `server`).
# ctest runs two tests at a time (the test presets' `execution.jobs`); the tests that load the
# machine or measure timing (stream, fleet_load, slow_client, no_freeze, e2e) are RUN_SERIAL. The
# sanitizer builds leave out the benchmarks (SHIPTWIN_BUILD_BENCH=OFF in their presets).
# `scripts/test.sh --quick` stops after step 3 (for a fast local loop); `--no-sanitizers` after 4.
#
# `scripts/test.sh --interop` runs only the interoperability test against a real third-party
# Signal K server (tests/interop/test_signalk_server.py; not part of the CI run above): it installs
# signalk-server 2.23.0 from the npm registry into a cache outside the build and the repository
# (~270 MB, about 1.5 min; $SHIPTWIN_SIGNALK_SERVER_DIR, default
# ${XDG_CACHE_HOME:-~/.cache}/shiptwin/signalk-server-2.23.0) when it is not there yet, builds the
# Release server and runs the test. signalk-server 2.23.0 needs Node 20 or newer.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0 sanitizers=1 interop=0
for arg in "$@"; do
  case $arg in
    --quick) quick=1 ;;
    --no-sanitizers) sanitizers=0 ;;
    --sanitizers) sanitizers=1 ;; # the default; kept so older command lines work
    --interop) interop=1 ;;
    *) echo "usage: scripts/test.sh [--quick] [--no-sanitizers] | --interop" >&2; exit 2 ;;
  esac
done

step() { printf '\n=== %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

if ((interop)); then
  signalk_version=2.23.0
  signalk_dir=${SHIPTWIN_SIGNALK_SERVER_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/shiptwin/signalk-server-$signalk_version}
  step "dependencies"
  scripts/install-deps.sh test
  step "signalk-server $signalk_version ($signalk_dir)"
  # Debian 12's own nodejs is 18: too old for signalk-server 2.23.0 (engines: node >= 20).
  node_major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
  if ((node_major < 20)); then
    echo "signalk-server $signalk_version needs Node 20 or newer; this machine has $(node --version 2>/dev/null || echo 'no node')" >&2
    exit 1
  fi
  installed=$(node -p "require('$signalk_dir/node_modules/signalk-server/package.json').version" 2>/dev/null || true)
  if [[ $installed != "$signalk_version" ]]; then
    # Into a fresh folder, moved into place only when complete: an interrupted install is redone.
    # --ignore-scripts: no native add-on (serial ports, CAN) or install hook is needed here.
    tmp="$signalk_dir.partial"
    rm -rf "$tmp" && mkdir -p "$tmp"
    start=$(date +%s)
    npm install --prefix "$tmp" "signalk-server@$signalk_version" --save-exact --no-audit --no-fund \
      --ignore-scripts --loglevel=error
    rm -rf "$signalk_dir" && mv "$tmp" "$signalk_dir"
    echo "installed in $(($(date +%s) - start)) s, $(du -sm "$signalk_dir" | cut -f1) MB"
  fi
  step "release build (shiptwin-server)"
  cmake --preset release >/dev/null
  cmake --build --preset release --target shiptwin-server
  step "interop test (signalk-server $signalk_version)"
  SHIPTWIN_SERVER_BIN=build/release/server/shiptwin-server SHIPTWIN_STATIC_DIR=web_static \
    SIGNALK_SERVER_DIR="$signalk_dir" timeout 600 /usr/bin/python3 tests/interop/test_signalk_server.py
  step "done"
  exit 0
fi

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
