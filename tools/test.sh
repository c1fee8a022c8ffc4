#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Sets up, builds (warnings as errors) and runs every test; then builds the tree again with clang
# and ASan + UBSan (build-asan), runs a short smoke run of every fuzz target and the unit tests
# under the sanitizers; ends with that ctest's summary.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/tools/setup.sh"
build="${PLUMB_BUILD_DIR:-$root/build}"
jobs="$(nproc)"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPLUMB_WERROR=ON >/dev/null
cmake --build "$build" -j "$jobs"
(cd "$build" && ctest --output-on-failure -j "$jobs" --timeout 900 "$@")

# The sanitizer pass: one clang tree for the fuzzers and the unit tests (tools/fuzz.sh configures
# it), every fuzz target on its seeds plus FUZZ_SMOKE_RUNS inputs, the unit tests.
asan="${PLUMB_ASAN_BUILD_DIR:-$root/build-asan}"
PLUMB_FUZZ_BUILD_DIR="$asan" "$root/tools/fuzz.sh" --build-all --no-run
PLUMB_FUZZ_BUILD_DIR="$asan" FUZZ_RUNS="${FUZZ_SMOKE_RUNS:-3000}" "$root/tools/fuzz.sh" --no-build
cd "$asan"
# Leaks are checked by the fuzzers (the parsers); the unit tests also open videos, and OpenCV's
# videoio plugins (GStreamer, libusb) leak at exit, outside plumb.
ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}" \
  ctest --output-on-failure -j "$jobs" --timeout 900 -L unit
