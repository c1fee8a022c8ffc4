#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan, in a build folder of their
# own) and runs each for FUZZ_RUNS executions from its committed seed corpus; prints a table of
# target / executions / exec/s / crashes / new corpus entries and exits non-zero on any crash,
# sanitizer report, timeout or out-of-memory.
#
# Usage: tools/fuzz.sh [--no-build] [--build-all] [--no-run] [TARGET...]
#   --build-all  build every target of the tree (the unit tests too), not only the fuzzers
#   --no-build   run what is built; --no-run: configure and build only
#   TARGET       e.g. obs_csv lcm_command (default: every target of tests/fuzz)
# Environment:
#   FUZZ_RUNS            executions per target (default 1000000)
#   FUZZ_JOBS            targets run at once (default 1)
#   FUZZ_TIMEOUT         seconds one input may take before it counts as a hang (default 30)
#   FUZZ_MAX_TIME        stop a target after this many seconds even before FUZZ_RUNS (default:
#                        no limit; the table shows the executions it reached)
#   PLUMB_FUZZ_BUILD_DIR build folder (default build-fuzz); FUZZ_OUT: where each target's new
#                        corpus entries, log and crash files go (default <build>/fuzz-out)
#   PLUMB_BUILD_JOBS     parallel compile jobs (default: the number of cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_FUZZ_BUILD_DIR:-$root/build-fuzz}"
runs="${FUZZ_RUNS:-1000000}"
jobs="${FUZZ_JOBS:-1}"
timeout_s="${FUZZ_TIMEOUT:-30}"
max_time="${FUZZ_MAX_TIME:-0}"
out_root="${FUZZ_OUT:-$build/fuzz-out}"
do_build=1 do_run=1 build_target=plumb_fuzzers
targets=()
for a in "$@"; do
  case "$a" in
    --no-build) do_build=0 ;;
    --no-run) do_run=0 ;;
    --build-all) build_target=all ;;
    -h|--help) sed -n '2,20p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $a" >&2; exit 2 ;;
    *) targets+=("$a") ;;
  esac
done

if ((do_build)); then
  cc="$(command -v clang-14 || command -v clang || true)"
  cxx="$(command -v clang++-14 || command -v clang++ || true)"
  [[ -n "$cc" && -n "$cxx" ]] || { echo "fuzz.sh: needs clang (tools/setup.sh installs it)" >&2; exit 1; }
  # Optimized like a release (the fuzzers' speed), assertions kept (they are checks too), line
  # tables for the reports' stack traces.
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
        -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -gline-tables-only" \
        -DPLUMB_BUILD_FUZZERS=ON -DPLUMB_SANITIZE=address,undefined -DPLUMB_WERROR=ON \
        -DPLUMB_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build "$build" -j "${PLUMB_BUILD_JOBS:-$(nproc)}" --target "$build_target"
fi
((do_run)) || exit 0

list="$build/tests/fuzz/fuzz_targets.txt"
[[ -f "$list" ]] || { echo "fuzz.sh: no fuzz targets built in $build" >&2; exit 1; }
if ((${#targets[@]} == 0)); then
  mapfile -t targets < <(grep -v '^$' "$list")
fi

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

# Runs one target; leaves its log and a one-line result in $out_root/<target>/.
run_one() {
  local t="$1"
  local bin="$build/tests/fuzz/${t}_fuzzer" seeds="$root/tests/fuzz/corpus/$t"
  local out="$out_root/$t"
  rm -rf "$out"
  mkdir -p "$out/new" "$out/artifacts"
  if [[ ! -x "$bin" ]]; then
    echo "$t 0 0 missing-binary 0" >"$out/result"
    return
  fi
  [[ -d "$seeds" ]] || mkdir -p "$seeds"
  local rc=0
  # New inputs go to the first folder; the committed seeds (second) are only read.
  "$bin" -runs="$runs" -max_total_time="$max_time" -timeout="$timeout_s" -print_final_stats=1 \
         -artifact_prefix="$out/artifacts/" "$out/new" "$seeds" >"$out/log" 2>&1 || rc=$?
  local execs rate artifacts reports new
  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$out/log" | tail -1)"
  rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$out/log" | tail -1)"
  artifacts="$(find "$out/artifacts" -type f | wc -l)"
  reports="$(grep -cE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|property violated' "$out/log" || true)"
  new="$(find "$out/new" -type f | wc -l)"
  local crashes=$((artifacts > reports ? artifacts : reports))
  if ((rc != 0 && crashes == 0)); then crashes=1; fi
  echo "$t ${execs:-0} ${rate:-0} $crashes $new" >"$out/result"
}

pids=()
for t in "${targets[@]}"; do
  run_one "$t" &
  pids+=($!)
  if ((${#pids[@]} >= jobs)); then
    wait "${pids[0]}"
    pids=("${pids[@]:1}")
  fi
done
wait

failed=0
printf '%-24s %12s %10s %8s %12s\n' target executions exec/s crashes "new corpus"
for t in "${targets[@]}"; do
  read -r name execs rate crashes new <"$out_root/$t/result"
  printf '%-24s %12s %10s %8s %12s\n' "$name" "$execs" "$rate" "$crashes" "$new"
  if [[ "$crashes" != 0 ]]; then
    failed=1
    echo "  $t: see $out_root/$t/log; inputs in $out_root/$t/artifacts/" >&2
  fi
done
exit "$failed"
