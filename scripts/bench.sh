#!/bin/bash
# The benchmark suite (docs/performance.md): builds Release with `cmake --preset release`
# (or into $SHIPTWIN_BENCH_BUILD), raises the open-files limit for the many sockets, installs `hey`
# when missing, then runs bench/suite.py, which prints a table and writes JSON
# (build/bench/results.json unless --out). Everything talks to 127.0.0.1 only; every wait is bounded.
#   scripts/bench.sh                 the whole suite (~10 min on 2 cores)
#   scripts/bench.sh --quick         10 s windows (~5 min), for a smoke run
#   scripts/bench.sh --only core,paper   some sections (core paper capacity subs memory fanout rest startup)
#   scripts/bench.sh measured [ARGS]     bench/measured_bench.py instead (2,000 measured twins fed at
#                                        10 Hz over their streams; --batch-s 0.5: 5 items per message;
#                                        builds only shiptwin-server; ~2 min)
#   scripts/bench.sh experiment [ARGS]   bench/twin_experiment.py instead (issue 15's twin experiment:
#                                        truth ships fed, corrupted, into measured twins that estimate
#                                        the sea; builds only shiptwin-server; ~27 min, --quick ~6 min)
set -euo pipefail
cd "$(dirname "$0")/.."
targets=(shiptwin-server shiptwin-sim core_bench shiptwin-loadgen)
measured=0
experiment=0
if [[ ${1:-} == measured ]]; then
  measured=1
  shift
  targets=(shiptwin-server)
elif [[ ${1:-} == experiment ]]; then
  experiment=1
  shift
  targets=(shiptwin-server)
fi
if [[ -n ${SHIPTWIN_BENCH_BUILD:-} ]]; then
  build=$SHIPTWIN_BENCH_BUILD
  [[ -f $build/CMakeCache.txt ]] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$build" -j2 --target "${targets[@]}" >/dev/null
else
  build=build/release
  cmake --preset release >/dev/null
  cmake --build --preset release --target "${targets[@]}" >/dev/null
fi

# Thousands of WebSocket connections (one per twin in the subscriber ladder): the server and the
# load client each need a descriptor per socket. Raise the hard limit when allowed (root).
ulimit -Hn 65536 2>/dev/null || true
ulimit -n "$(ulimit -Hn)"

if ((!measured && !experiment)) && ! command -v hey >/dev/null 2>&1; then
  if [[ $(id -u) -eq 0 ]]; then
    apt-get install -y -q hey >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1; apt-get install -y -q hey >/dev/null 2>&1; } || true
  elif command -v sudo >/dev/null 2>&1; then
    sudo apt-get install -y -q hey >/dev/null 2>&1 || true
  fi
fi

echo "bench: build $build, open files $(ulimit -n), load average $(cut -d' ' -f1-3 /proc/loadavg)" >&2
if ((measured)); then
  exec /usr/bin/python3 bench/measured_bench.py --build "$build" "$@"
fi
if ((experiment)); then
  exec /usr/bin/python3 bench/twin_experiment.py --build "$build" "$@"
fi
exec /usr/bin/python3 bench/suite.py --build "$build" "$@"
