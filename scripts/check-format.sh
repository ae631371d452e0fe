#!/usr/bin/env bash
# Fails when any C++ source differs from clang-format's output (.clang-format at the root).
set -euo pipefail
cd "$(dirname "$0")/.."
files=$(git ls-files '*.h' '*.cpp' 2>/dev/null || find core api server tools tests bench -name '*.h' -o -name '*.cpp')
[[ -n $files ]] || exit 0
bad=$(clang-format --dry-run --Werror $files 2>&1 | grep -o '^[^:]*:' | sort -u || true)
if [[ -n $bad ]]; then
  echo "clang-format differs in: $bad (run: clang-format -i <files>)"; exit 1
fi
