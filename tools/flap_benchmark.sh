#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Resource benchmark (issue 13): plumbd with 16 synthetic cameras (640x480, 30 fps, images looped
# by prerender_frames so that rendering does not swamp the machine), collecting for
# FLAP_SECONDS (default 600) while one camera flaps (pulled out through the synthetic backend's
# fault file for FLAP_OUT_S seconds every FLAP_PERIOD_S seconds; plumbd reopens it with backoff).
# Prints every minute: plumbd's current and peak RSS (VmRSS, VmHWM), instants collected, the
# flapping camera's state and reopens, so that a leak or an unbounded queue shows as a rising
# peak. The collection keeps one instant per 0.5 s (min_instant_interval_s), so the dataset
# itself grows by ~1200 instants in 10 minutes.
#   PLUMB_BUILD_DIR  build folder (default: build/)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$(cd "${PLUMB_BUILD_DIR:-$root/build}" && pwd)"
seconds="${FLAP_SECONDS:-600}"
period="${FLAP_PERIOD_S:-20}"
out_s="${FLAP_OUT_S:-6}"
for exe in daemon/plumbd tools/plumb; do
  [[ -x "$build/$exe" ]] || { echo "flap_benchmark.sh: $build/$exe is not built" >&2; exit 2; }
done
if [[ "${PLUMB_FLAP_INSIDE:-0}" != 1 ]]; then
  if [[ $(id -u) -eq 0 ]]; then ns=(unshare -n); else ns=(unshare -rn); fi
  exec env PLUMB_FLAP_INSIDE=1 PLUMB_BUILD_DIR="$build" "${ns[@]}" bash "$0" "$@"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo

work="$build/flap-benchmark"
rm -rf "$work"
mkdir -p "$work"
cat >"$work/room.yaml" <<EOF
seed: 5
cameras:
  count: 16
  image_size: [640, 480]
  focal_length_px: 650
  ring_radius_m: 2.5
  frame_rate_hz: 30
  exposure_us: 2000
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0], bead_radius_m: 0.012}
hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 100000}]
EOF
cat >"$work/plumbd.yaml" <<EOF
name: flap
role: all
state_directory: $work/state
status_period_s: 1.0
lcm: {url: "udpm://239.255.76.67:7667?ttl=0"}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
backends:
  synthetic: {room: $work/room.yaml, seed: 1, realtime: "true", prerender_frames: "60",
              fault_file: $work/faults}
cameras: [{backend: synthetic, device: "*"}]
collection: {instants_per_camera: 20000, max_instants: 20000, min_beads: 3,
             min_instant_interval_s: 0.5, auto_solve: false, start_on_boot: true}
security: {control_socket: $work/plumbd.sock}
EOF
"$build/daemon/plumbd" --config "$work/plumbd.yaml" >"$work/plumbd.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true; [[ -n "${flapper:-}" ]] && kill $flapper 2>/dev/null || true' EXIT
flap=cam7
(
  sleep 10
  while :; do
    echo $flap >"$work/faults"
    sleep "$out_s"
    : >"$work/faults"
    sleep $((period - out_s))
  done
) &
flapper=$!

mib() { awk -v k="$1" '$1 == k":" {printf "%.1f", $2 / 1024}' "/proc/$pid/status"; }
printf '%6s %10s %10s %9s %-9s %8s\n' minute "rss MiB" "peak MiB" instants "$flap" reopens
start=$(date +%s)
minute=0
while :; do
  sleep 60
  minute=$((minute + 1))
  kill -0 $pid 2>/dev/null || { echo "plumbd died; log: $work/plumbd.log" >&2; exit 1; }
  status="$("$build/tools/plumb" ctl status --socket "$work/plumbd.sock" --timeout 3 || true)"
  instants="$(sed -nE 's/^ *instants ([0-9]+) .*/\1/p' <<<"$status" | head -1)"
  line="$(grep -E "^ +$flap " <<<"$status" || true)"
  state="$(awk '{print $6}' <<<"$line")"
  reopens="$(grep -c "'$flap' is back" "$work/plumbd.log" || true)"
  printf '%6d %10s %10s %9s %-9s %8s\n' $minute "$(mib VmRSS)" "$(mib VmHWM)" \
    "${instants:-?}" "${state:-?}" "$reopens"
  (($(date +%s) - start >= seconds)) && break
done
