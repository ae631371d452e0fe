#!/usr/bin/env bash
# Container test (docs/deployment.md): builds the real image from docker/Dockerfile with podman
# (no Docker engine or registry needed: the base image is made locally with debootstrap), then
# runs tests/deploy/container_test.py against it: health check, REST + WebSocket, exit 0 on
# SIGTERM, twin restored from the state volume by a new container.
# Slow: the image build compiles the project and runs the unit tests (about 10-15 min on 2 cores).
# Usage: scripts/container-test.sh [IMAGE_TAG]   (root: podman runs rootful here)
set -euo pipefail
cd "$(dirname "$0")/.."
tag=${1:-localhost/shiptwin:test}
[[ $(id -u) -eq 0 ]] || { echo "container-test: run as root (rootful podman)"; exit 1; }

missing=()
for p in podman buildah runc debootstrap python3-websockets; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The Dockerfile asks for debian:bookworm-slim; with no registry, make it from Debian's archive.
base=docker.io/library/debian:bookworm-slim
if ! podman image exists "$base"; then
  rootfs=$(mktemp -d /tmp/shiptwin-rootfs.XXXX)
  echo "making the base image $base with debootstrap"
  debootstrap --variant=minbase bookworm "$rootfs" >/tmp/shiptwin-debootstrap.log 2>&1 \
    || { echo "debootstrap failed: $(tail -1 /tmp/shiptwin-debootstrap.log)"; exit 1; }
  tar -C "$rootfs" -c . | podman import - "$base" >/dev/null
  rm -rf "$rootfs"
fi

# The image takes the dashboard's uPlot from node_modules (the pinned package npm ci installs).
if [[ ! -f node_modules/uplot/dist/uPlot.iife.min.js ]]; then
  command -v npm >/dev/null 2>&1 || scripts/install-deps.sh test
  npm ci --no-audit --no-fund
fi

# crun cannot set rlimits or cgroups in this sandbox; runc can once default ulimits are cleared.
conf=$(mktemp /tmp/shiptwin-containers.XXXX.conf)
trap 'rm -f "$conf"' EXIT
printf '[containers]\ndefault_ulimits = []\npids_limit = 0\n' >"$conf"

log=/tmp/shiptwin-image-build.log
echo "building $tag from docker/Dockerfile (log: $log)"
SECONDS=0
if ! podman build --format docker --isolation chroot --pull=never -f docker/Dockerfile -t "$tag" . \
     >"$log" 2>&1; then
  tail -30 "$log"; echo "image build failed after ${SECONDS}s"; exit 1
fi
build_s=$SECONDS
size=$(podman image inspect "$tag" --format '{{.Size}}')
echo "image $tag built in ${build_s}s, $((size / 1000000)) MB"
grep -A6 '^runtime packages:' "$log" | head -7 || true

CONTAINERS_CONF=$conf /usr/bin/python3 tests/deploy/container_test.py --image "$tag" \
  --containers-conf "$conf"
