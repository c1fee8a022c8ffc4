#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Issue 11's numbers on rendered frames: a 5-camera room of 1024x768 at 60 fps, 300 frames, a
# string of 4 beads, rendered by `plumb simulate`, tracked by `plumb track`, solved by `plumb
# solve`, compared with the simulation's ground truth (tools/rendered_table.py), one row per case:
#   synchronized        global shutter, 0.5 ms exposure, one trigger
#   free running        random phase over a frame period, stamp latencies within +-8 ms, own
#                       frame counters, 2 ms exposure
#   rolling 20 us/row   synchronized, rows read 20 us apart (the issue's 25 us/row reads 768
#                       rows out in 19.2 ms, longer than the 16.7 ms frame: refused as bad input)
#   rolling 25 us/row   the issue's line delay at 50 fps, whose 20 ms frame holds the readout
#   4 ms exposure       synchronized, motion blur
#   bound               the synchronized case's exact bead centres + 0.03 px noise (the tracker's
#                       accuracy), same instants: what the room allows
# Columns: the solve's rms; mean (error / reported sd)^2 over fx fy cx cy of every camera; the
# worst focal and principal-point errors in % of the focal length; the worst rotation (deg) and
# centre position (mm) relative to camera 0; the worst clock-offset error (us) and line-delay
# error (%).
#
# Usage: tools/rendered_table.sh [--build DIR] [--work DIR] [--seed S] [--cases LIST]
#   --build DIR   the build folder with tools/plumb (default: build)
#   --work DIR    scratch folder (default: DIR/rendered-table)
#   --seed S      the rooms' seed (default 1)
#   --cases LIST  comma list of sync,free,rolling,rolling25,blur,bound (default: all)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
work=""
seed=1
cases="sync,free,rolling,rolling25,blur,bound"
while (($#)); do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --cases) cases="$2"; shift 2 ;;
    -h|--help) sed -n '2,25p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "rendered_table.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
plumb="$build/tools/plumb"
[[ -x "$plumb" ]] || { echo "rendered_table.sh: no $plumb (build first)" >&2; exit 1; }
python="$root/.venv/bin/python"
[[ -x "$python" ]] || python=python3
work="${work:-$build/rendered-table}"
mkdir -p "$work"

# The room of one case: $1 exposure (us), $2 phase, $3 latency spread (ms), $4 own counters,
# $5 line delay (us), $6 noise of OBS_noisy.csv (px), $7 frame rate (Hz, default 60).
room() {
  cat <<EOF
seed: $seed
cameras:
  count: 5
  image_size: [1024, 768]
  focal_length_px: 900
  ring_radius_m: 2.5
  frame_rate_hz: ${7:-60}
  exposure_us: $1
  timing: {phase: $2, latency_spread_ms: $3, own_counters: $4}
  line_delay_us: $5
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 5}
sampling: {instant_rate_hz: ${7:-60}}
observations: {noise_sigma_px: $6}
render: {distractors: {count: 0}}
EOF
}

# Simulates, tracks and solves one case; prints its row.
run_case() {
  local name="$1" label="$2" dir="$work/$1"
  shift 2
  rm -rf "$dir"
  mkdir -p "$dir"
  room "$@" > "$dir/room.yaml"
  local t0=$SECONDS
  "$plumb" simulate --room "$dir/room.yaml" --out "$dir/sim" --frames 300 --quiet > "$dir/log" 2>&1
  local inputs=()
  for d in "$dir"/sim/*/; do
    [[ -f "$d/timestamps.csv" ]] && inputs+=(--input "$(basename "$d")=$d")
  done
  local obs="$dir/tracked.csv"
  if [[ "$name" == bound ]]; then
    obs="$dir/sim/OBS_noisy.csv"
  else
    "$plumb" track "${inputs[@]}" --rig "$dir/sim/RIG.yaml" --out "$obs" --quiet >> "$dir/log" 2>&1
  fi
  if ! "$plumb" solve --observations "$obs" --rig "$dir/sim/RIG.yaml" --out "$dir/CALIB.json" \
      --quiet >> "$dir/log" 2>&1; then
    [[ -f "$dir/CALIB.json" ]] || { printf '%-28s  solve failed: %s\n' "$label" "$(tail -1 "$dir/log")"; return; }
  fi
  printf '%s  (%ds)\n' "$("$python" "$root/tools/rendered_table.py" "$dir/CALIB.json" \
    "$dir/sim/ground_truth.json" "$label")" $((SECONDS - t0))
}

echo "== Rendered frames: 5 cameras 1024x768, 300 frames at 60 fps, 4 beads, seed $seed =="
"$python" -c "import sys; sys.path.insert(0, '$root/tools'); import rendered_table; print(rendered_table.HEADER)"
IFS=, read -r -a selected <<< "$cases"
for c in "${selected[@]}"; do
  case "$c" in
    sync) run_case sync "synchronized" 500 fixed 0 false 0 0.3 ;;
    free) run_case free "free running, 2 ms exp." 2000 random 8 true 0 0.3 ;;
    rolling) run_case rolling "rolling 20 us/row" 500 fixed 0 false 20 0.3 ;;
    rolling25) run_case rolling25 "rolling 25 us/row, 50 fps" 500 fixed 0 false 25 0.3 50 ;;
    blur) run_case blur "4 ms exposure" 4000 fixed 0 false 0 0.3 ;;
    bound) run_case bound "bound (exact + 0.03 px)" 500 fixed 0 false 0 0.03 ;;
    *) echo "rendered_table.sh: unknown case $c" >&2; exit 2 ;;
  esac
done
