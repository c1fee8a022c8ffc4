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
# By default (PLUMB_ASAN_SCOPE=parsers) it builds and runs the tests of the parsers and decoders,
# which keeps the whole command under 45 minutes on 2 cores; PLUMB_ASAN_SCOPE=unit builds the
# whole tree and runs every unit test under the sanitizers (about 25 minutes more).
asan="${PLUMB_ASAN_BUILD_DIR:-$root/build-asan}"
parser_tests=(observations_csv_test rig_yaml_test calibration_json_test config_test
              lcm_messages_test signed_message_test event_log_test lcmlog_dataset_test
              state_directory_test file_backend_test)
if [[ "${PLUMB_ASAN_SCOPE:-parsers}" == parsers ]]; then
  PLUMB_FUZZ_BUILD_DIR="$asan" "$root/tools/fuzz.sh" --no-run
  cmake --build "$asan" -j "$jobs" --target "${parser_tests[@]}"
  selection=(-L unit -R 'ObservationsCsv|RigYaml|CalibrationJson|Config|LcmMessages|SignedMessage|EventLog|Lcmlog|StateDirectory|FileBackend|fuzz_lcm_seeds')
else
  PLUMB_FUZZ_BUILD_DIR="$asan" "$root/tools/fuzz.sh" --build-all --no-run
  selection=(-L unit)
fi
PLUMB_FUZZ_BUILD_DIR="$asan" FUZZ_RUNS="${FUZZ_SMOKE_RUNS:-3000}" "$root/tools/fuzz.sh" --no-build
cd "$asan"
# Leaks are checked by the fuzzers (the parsers); the unit tests also open videos, and OpenCV's
# videoio plugins (GStreamer, libusb) leak at exit, outside plumb.
ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}" \
  ctest --output-on-failure -j "$jobs" --timeout 900 "${selection[@]}"
