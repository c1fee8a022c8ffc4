#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The main job, end to end on a simulated capture room: sets up the machine, builds `plumb`,
# renders the embedded default room (8 cameras around a swinging bead string) and prints what a
# calibration would get; then tracks the rendered frames and calibrates when this build has the
# `track` and `solve` commands.
#   PLUMB_BUILD_DIR   build folder (default: build/)
#   PLUMB_DEMO_DIR    output folder (default: <build>/demo)
#   PLUMB_DEMO_FRAMES instants to render (default: 120)
#   PLUMB_DEMO_ROOM   room YAML (default: the embedded room)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/tools/setup.sh"
build="${PLUMB_BUILD_DIR:-$root/build}"
out="${PLUMB_DEMO_DIR:-$build/demo}"
frames="${PLUMB_DEMO_FRAMES:-120}"
room_args=()
if [[ -n "${PLUMB_DEMO_ROOM:-}" ]]; then room_args=(--room "$PLUMB_DEMO_ROOM"); fi

echo "== building plumb in $build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j "$(nproc)" --target plumb
plumb="$build/tools/plumb"
has_command() { "$plumb" help | grep -Eq "^  $1 "; }

echo
echo "== rendering the simulated room into $out ($frames instants)"
rm -rf "$out"
"$plumb" simulate "${room_args[@]}" --out "$out" --frames "$frames"

cameras=()
while IFS= read -r line; do cameras+=("$line"); done < <(
  sed -n 's/^  - id: "\{0,1\}\([^"]*\)"\{0,1\}$/\1/p' "$out/RIG.yaml")
if has_command track; then
  echo
  echo "== tracking the beads in the rendered frames"
  inputs=()
  for c in "${cameras[@]}"; do inputs+=(--input "$c=$out/$c"); done
  "$plumb" track "${inputs[@]}" --rig "$out/RIG.yaml" --out "$out/OBS_tracked.csv"
  echo "exact bead observations: $(($(wc -l <"$out/OBS.csv") - 1)),"\
       "tracked: $(($(wc -l <"$out/OBS_tracked.csv") - 1))"
fi
if has_command solve; then
  echo
  echo "== calibrating from the tracked beads"
  obs="$out/OBS_tracked.csv"
  [[ -f "$obs" ]] || obs="$out/OBS_noisy.csv"
  "$plumb" solve --observations "$obs" --rig "$out/RIG.yaml" --out "$out/CALIB.json"
  echo "calibration: $out/CALIB.json (truth: $out/ground_truth.json)"
fi
