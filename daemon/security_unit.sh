#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Rates the hardening of the plumbd unit with `systemd-analyze security --offline=true` (systemd
# >= 252) and fails when the overall exposure is above 2.0 ("OK"). Prints the score and the
# settings that still cost exposure. Usage: security_unit.sh UNIT PLUMBD_BINARY.
# Exit 77 (skipped) without systemd-analyze or without offline analysis.
set -euo pipefail
unit="$1"
binary="$2"
command -v systemd-analyze >/dev/null || { echo "no systemd-analyze: skipped"; exit 77; }
systemd-analyze security --help 2>&1 | grep -q -- '--offline' ||
  { echo "systemd-analyze has no --offline (systemd < 250): skipped"; exit 77; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sed "s#^ExecStart=[^ ]*#ExecStart=$binary#" "$unit" >"$tmp/plumbd.service"
out="$(systemd-analyze security --offline=true --no-pager "$tmp/plumbd.service" 2>&1)" || true
score="$(sed -n 's/.*Overall exposure level for plumbd.service: \([0-9.]*\).*/\1/p' <<<"$out")"
[[ -n "$score" ]] || { echo "no exposure level in the output:"; echo "$out"; exit 1; }
echo "settings that still cost exposure:"
grep '✗' <<<"$out" | sed 's/  */ /g; s/^/  /' || true
echo "plumbd.service exposure: $score (limit 2.0)"
# --threshold is in tenths: non-zero exit when the exposure is above 2.0.
if ! systemd-analyze security --offline=true --threshold=20 "$tmp/plumbd.service" >/dev/null 2>&1; then
  echo "exposure $score is above 2.0"
  exit 1
fi
