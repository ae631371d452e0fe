#!/usr/bin/env bash
# Installs the Debian 12 packages shiptwin needs, only those missing; safe to rerun.
# Usage: scripts/install-deps.sh [build|test|all]   (run as root or with sudo available)
set -euo pipefail
what=${1:-build}
pkgs=(build-essential cmake pkg-config libeigen3-dev libsundials-dev libboost-dev nlohmann-json3-dev
      libgtest-dev libgmock-dev libbenchmark-dev clang-format curl)
if [[ $what == test || $what == all ]]; then
  # python3-venv, -pip, -setuptools, -wheel: the Python client's documented install
  # (clients/python/README.md: a --system-site-packages venv, pip --no-build-isolation), which
  # tests/clients/python/test_readme.py runs as written.
  pkgs+=(python3 python3-websockets python3-jsonschema python3-yaml python3-nmea2 chromium clang
        python3-venv python3-pip python3-setuptools python3-wheel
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
