#!/usr/bin/env bash
# Writes the OpenAPI document with shiptwin-openapi and lints it with the pinned @redocly/cli
# (package.json): no errors and no warnings. Skips (77) when node or the npm packages are absent.
set -u
tool=$1 root=$2
command -v npx >/dev/null 2>&1 || { echo "npx not found: skipping"; exit 77; }
[[ -x $root/node_modules/.bin/redocly ]] || { echo "node_modules lacks @redocly/cli (run npm ci): skipping"; exit 77; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$tool" "$tmp/openapi.json" || { echo "shiptwin-openapi failed"; exit 1; }
cd "$root" || exit 1
out=$(npx --no-install redocly lint "$tmp/openapi.json" 2>&1); rc=$?
echo "$out"
[[ $rc -eq 0 ]] || { echo "redocly lint failed ($rc)"; exit 1; }
if grep -qiE 'warning|error' <<<"$(grep -vE 'Woohoo|validated in' <<<"$out")"; then
  echo "redocly lint reported warnings"; exit 1
fi
echo "OpenAPI document lints clean"
