#!/usr/bin/env bash
# Installs the Debian 12 packages shiptwin needs, only those missing; safe to rerun.
# Usage: scripts/install-deps.sh [build|test|all]   (run as root or with sudo available)
set -euo pipefail
what=${1:-build}
pkgs=(build-essential cmake pkg-config libeigen3-dev libsundials-dev libboost-dev nlohmann-json3-dev
      libgtest-dev libgmock-dev libbenchmark-dev clang-format curl)
if [[ $what == test || $what == all ]]; then
  pkgs+=(python3 python3-websockets python3-jsonschema python3-yaml python3-nmea2 chromium clang
        libclang-rt-14-dev
        libomp-14-dev nginx)
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node/npm: this kind of machine ships its own node; install Debian's only when npm is absent.
if [[ $what == test || $what == all ]] && ! command -v npm >/dev/null 2>&1; then
  missing+=(nodejs npm)
fi
if ((${#missing[@]})); then
  SUDO=; [[ $(id -u) -eq 0 ]] || SUDO=sudo
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
