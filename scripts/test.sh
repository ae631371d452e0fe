#!/usr/bin/env bash
# The CI test suite: installs what is missing, builds Release into build/release, runs every
# test (unit, integration, golden, e2e) through ctest, and checks formatting.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh test
scripts/check-format.sh
cmake --preset release >/dev/null
cmake --build --preset release
ctest --preset release --timeout 900
