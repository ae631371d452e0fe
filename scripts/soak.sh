#!/usr/bin/env bash
# Soak test (docs/reliability.md; not part of the CI test command): a Release shiptwin-server on loopback
# with twins created and deleted continuously (100 long-lived twins plus ~2 created and ~2 deleted
# per second), 12 stream clients coming and going, a fleet client subscribing and unsubscribing,
# REST reads, forecasts and snapshots every 5 s; after a 2-minute warm-up it measures for MINUTES
# (default 10) and reports the RSS slope (pass < 1 MB/min) and the p99 tick lateness
# (pass < 20 ms). Bounded: it ends after warm-up + MINUTES (plus shutdown).
#
#   scripts/soak.sh [MINUTES]           e.g. scripts/soak.sh 10  (12 minutes in all)
#   scripts/soak.sh --hostile [--duration-s 300] [--shutdown-timeout-s 8] [other options]
#       the hostile variant (tests/soak/hostile.py): 1000 healthy twins beside tiny time scales,
#       CVODE twins and forecasts at the admission limits, and 60 sockets that never read their
#       answers; PASS needs /livez p99 < 100 ms, every healthy twin's real-time factor >= 0.99,
#       RSS < 600 MB and an exit within --shutdown-timeout-s of SIGTERM (`--help` lists options).
# Environment: SHIPTWIN_SERVER_BIN to use a built binary (default: build/release, built here
# with the release preset), SOAK_ARGS for more soak.py options (--base-twins, --stream-clients,
# --warmup-minutes, --json).
set -euo pipefail
cd "$(dirname "$0")/.."
hostile=0
if [[ ${1:-} == --hostile ]]; then
  hostile=1
  shift
else
  minutes=${1:-10}
  [[ $minutes =~ ^[0-9]+([.][0-9]+)?$ ]] || {
    echo "usage: scripts/soak.sh [MINUTES] | scripts/soak.sh --hostile [OPTIONS]" >&2
    exit 2
  }
fi
if [[ -z ${SHIPTWIN_SERVER_BIN:-} ]]; then
  cmake --preset release >/dev/null
  cmake --build --preset release --target shiptwin-server >/dev/null
  SHIPTWIN_SERVER_BIN=$PWD/build/release/server/shiptwin-server
fi
export SHIPTWIN_SERVER_BIN SHIPTWIN_STATIC_DIR=${SHIPTWIN_STATIC_DIR:-$PWD/web_static}
ulimit -n 4096 2>/dev/null || true
if ((hostile)); then
  exec /usr/bin/python3 tests/soak/hostile.py "$@"
fi
# shellcheck disable=SC2086
exec /usr/bin/python3 tests/soak/soak.py --minutes "$minutes" ${SOAK_ARGS:-}
