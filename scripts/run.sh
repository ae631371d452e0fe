#!/usr/bin/env bash
# Quick start, command 1: installs what is missing (Debian packages; npm's uPlot for the
# dashboard), builds Release (cmake --preset release), then starts shiptwin-server with the
# dashboard the build assembles (build/release/web_static/dist: the page's files only, never the
# source folder with its CMakeLists.txt), one demo twin and --state-dir ./state on http://localhost:8080.
# Safe to rerun: every step only does what is missing. Extra arguments go to the server, e.g.
#   ./scripts/run.sh --sim-threads 4 --log-format json
# It listens on 127.0.0.1 (the contract's default); SHIPTWIN_HOST=0.0.0.0 ./scripts/run.sh opens it
# to other machines (with SHIPTWIN_ALLOWED_HOSTS=<the name they use>: other Hosts get 421),
# SHIPTWIN_PORT=9000 moves it (every flag has a SHIPTWIN_<NAME> variable).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh build
if [[ ! -f node_modules/uplot/dist/uPlot.iife.min.js ]]; then
  if ! command -v npm >/dev/null 2>&1; then
    SUDO=; [[ $(id -u) -eq 0 ]] || SUDO=sudo
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends nodejs npm
  fi
  npm ci --no-audit --no-fund
fi

cmake --preset release >/dev/null
cmake --build --preset release --target shiptwin-server web_static

exec build/release/server/shiptwin-server --static-dir build/release/web_static/dist \
  --state-dir ./state "$@"
