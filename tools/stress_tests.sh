#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Runs the timing-sensitive tests (real threads, sockets, clocks and cameras) many times while
# other processes keep every core busy, and prints a table of test / runs / failures: a test that
# fails by chance on a loaded machine also blocks CI, so the goal is 0 everywhere.
#
# Usage: tools/stress_tests.sh [--build DIR] [--runs N] [--load K] [--jobs J] [REGEX]
#   --build DIR  the configured, built build folder (default: build)
#   --runs N     runs of each test (default 50)
#   --load K     busy processes started alongside (default: the number of cores)
#   --jobs J     tests run at once by ctest (default 2)
#   REGEX        ctest -R filter (default: the timing-sensitive suites below)
# Logs of failed runs go to DIR/stress-out/. Exit status 1 when any run failed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
runs=50
load="$(nproc)"
jobs=2
regex='^(Aravis|Synchronizer|CaptureGroup|CaptureRunner|SyntheticBackend|V4l2|Libcamera|SdNotify|EventLog|Daemon|Lcm|UdpDrops)'
while (($#)); do
  case "$1" in
    --build) build="$(cd "$2" && pwd)"; shift 2 ;;  # Absolute: ctest runs in it.
    --runs) runs="$2"; shift 2 ;;
    --load) load="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "stress_tests.sh: unknown option $1" >&2; exit 2 ;;
    *) regex="$1"; shift ;;
  esac
done
[[ -f "$build/CTestTestfile.cmake" ]] || { echo "stress_tests.sh: $build is not a build folder" >&2; exit 2; }
mapfile -t tests < <(cd "$build" && ctest -N -R "$regex" | sed -n 's/^ *Test *#[0-9]*: //p')
((${#tests[@]})) || { echo "stress_tests.sh: no test matches '$regex'" >&2; exit 2; }
out="$build/stress-out"
mkdir -p "$out"

hogs=()
cleanup() { ((${#hogs[@]})) && kill "${hogs[@]}" 2>/dev/null; true; }
trap cleanup EXIT
for ((k = 0; k < load; ++k)); do
  (while :; do :; done) &
  hogs+=("$!")
done
echo "stress: ${#tests[@]} tests x $runs runs, $load busy processes, ctest -j$jobs"

declare -A failures=()
start=$(date +%s)
for ((r = 1; r <= runs; ++r)); do
  log="$out/run-$r.log"
  (cd "$build" && ctest -j"$jobs" -R "$regex" --output-on-failure >"$log" 2>&1) || true
  while read -r name; do
    failures["$name"]=$((${failures["$name"]:-0} + 1))
  done < <(sed -En 's/^[[:space:]]*[0-9]+ - (.*) \((Failed|Timeout|SEGFAULT|Subprocess aborted|Exception|Not Run)\)$/\1/p' "$log")
  grep -qE '[1-9][0-9]* tests failed out of' "$log" || rm -f "$log"  # Keep failed runs only.
  printf '\rrun %d/%d  failed runs so far: %d' "$r" "$runs" "$(ls "$out" | wc -l)"
done
echo
printf '%-78s %5s %8s\n' test runs failures
total=0
for t in "${tests[@]}"; do
  f=${failures["$t"]:-0}
  total=$((total + f))
  printf '%-78s %5d %8d\n' "$t" "$runs" "$f"
done
echo "total failures: $total in $(( $(date +%s) - start )) s (logs of failed runs: $out)"
((total == 0))
