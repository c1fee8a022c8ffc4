#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Fails listing the C++ files of the tree that clang-format (.clang-format) would change.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bad=()
while IFS= read -r -d '' f; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done < <(find solver capture daemon tools tests proto \( -name '*.h' -o -name '*.cc' \) -print0 2>/dev/null | sort -z)
if ((${#bad[@]})); then
  printf 'not formatted (run clang-format -i):\n'; printf '  %s\n' "${bad[@]}"; exit 1
fi
echo "all C++ files formatted"
