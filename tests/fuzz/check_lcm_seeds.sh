#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Fails when the committed LCM seed corpora differ from what write_lcm_seeds makes now (after a
# change of a .lcm type: regenerate them with `write_lcm_seeds tests/fuzz/corpus`).
# Usage: check_lcm_seeds.sh WRITE_LCM_SEEDS CORPUS_DIR
set -euo pipefail
writer="$1"
corpus="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$writer" "$tmp"
status=0
for dir in "$tmp"/*/; do
  name="$(basename "$dir")"
  for f in "$dir"*; do
    if ! cmp -s "$f" "$corpus/$name/$(basename "$f")"; then
      echo "stale or missing seed: $corpus/$name/$(basename "$f")"
      status=1
    fi
  done
done
((status == 0)) && echo "LCM seeds current"
exit "$status"
