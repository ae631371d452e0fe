#!/usr/bin/env bash
# Scale-out test (docs/deployment.md): two shiptwin-server replicas on loopback, each with its own
# state directory, behind Debian's nginx with docker/nginx/*.conf as shipped; twins spread over
# both, are reached through nginx over REST and WebSocket, and come back after a replica restarts.
# Usage: scripts/scaleout-test.sh   (builds shiptwin-server into build/release unless
#        SHIPTWIN_SERVER=/path/to/shiptwin-server is given; about 30 s after the build)
set -euo pipefail
cd "$(dirname "$0")/.."
missing=()
for p in nginx python3-websockets; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=; [[ $(id -u) -eq 0 ]] || SUDO=sudo
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
server=${SHIPTWIN_SERVER:-}
if [[ -z $server ]]; then
  scripts/install-deps.sh build
  cmake --preset release >/dev/null
  cmake --build --preset release --target shiptwin-server web_static
  server=build/release/server/shiptwin-server
fi
/usr/bin/python3 tests/deploy/scaleout_test.py --server "$server" --root .
