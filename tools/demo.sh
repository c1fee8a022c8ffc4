#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# README command (1), the main job: sets up the machine, builds plumb, then runs plumbd with the
# simulated capture room (8 cameras, the embedded default config) collecting, solving and
# publishing over real LCM UDP multicast, while the Python client example receives the
# calibration and prints it with its error against the renderer's ground truth.
#
# The daemon and the client run inside a private network namespace when the machine allows one
# (nothing leaves the host, and no multicast route is needed on it); otherwise on the host.
#   PLUMB_BUILD_DIR      build folder (default: build/)
#   PLUMB_DEMO_DIR       output folder (default: out/demo)
#   PLUMB_DEMO_INSTANTS  instants each camera must see before the solve (default: 300)
#   PLUMB_DEMO_HOST=1    run on the host's network instead, so that your own LCM tools
#                        (lcm-spy, a Python subscriber on the default LCM URL) see the bus
#                        and your browser the live page, http://127.0.0.1:8470/
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/tools/setup.sh"

build="${PLUMB_BUILD_DIR:-$root/build}"
work="${PLUMB_DEMO_DIR:-$root/out/demo}"
echo "demo: building plumbd and plumb in $build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j "$(nproc)" --target plumbd plumb >/dev/null

rm -rf "$work"
mkdir -p "$work"
echo "demo: ground truth of the embedded room (plumb simulate, the same room and seed)"
"$build/tools/plumb" simulate --out "$work/truth" --frames 1 --no-images --quiet >/dev/null

python="$root/.venv/bin/python"
cat >"$work/run.sh" <<EOS
set -euo pipefail
if [[ "\${PLUMB_DEMO_NETNS:-0}" == 1 ]]; then
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo
fi
# plumbd with the embedded default config: role all, the synthetic room of 8 cameras, collecting
# from the start, solving and publishing as soon as every camera has seen the string often enough.
"$build/daemon/plumbd" --config default --state-dir "$work/state" \\
    --set collection.instants_per_camera=\${PLUMB_DEMO_INSTANTS:-300} \\
    --set security.control_socket="$work/plumbd.sock" >"$work/plumbd.log" 2>&1 &
plumbd=\$!
trap 'kill -TERM \$plumbd 2>/dev/null || true' EXIT
status=0
"$python" "$root/tools/plumb_client.py" --types "$build/proto/python" --progress \\
    --ground-truth "$work/truth/ground_truth.json" --timeout 120 --json "$work/result.json" \\
    --max-focal-error-pct 1 --max-relative-position-error-mm 10 \\
    --max-relative-rotation-error-deg 0.5 || status=\$?
"$build/tools/plumb" ctl status --socket "$work/plumbd.sock" --timeout 3 || true
kill -TERM \$plumbd
wait \$plumbd || status=\$?
trap - EXIT
exit \$status
EOS

echo "demo: plumbd (8 synthetic cameras, 1280x1024) and the Python client over LCM multicast"
start=$(date +%s)
status=0
hint="to watch the bus (lcm-spy, a Python subscriber) and the live page, run PLUMB_DEMO_HOST=1 tools/demo.sh"
if [[ "${PLUMB_DEMO_HOST:-0}" == 1 ]]; then
  echo "demo: on the host's network: watch PLUMB_CALIBRATION and PLUMB_STATUS with lcm-spy or" \
       "any subscriber on the default LCM URL, and the live page at http://127.0.0.1:8470/"
  bash "$work/run.sh" || status=$?
elif [[ $(id -u) -eq 0 ]] && unshare -n true 2>/dev/null; then
  echo "demo: in a private network namespace, out of reach of your own LCM tools; $hint"
  PLUMB_DEMO_NETNS=1 unshare -n bash "$work/run.sh" || status=$?
elif unshare -rn true 2>/dev/null; then
  echo "demo: in a private network namespace, out of reach of your own LCM tools; $hint"
  PLUMB_DEMO_NETNS=1 unshare -rn bash "$work/run.sh" || status=$?
else
  echo "demo: no private network namespace here; using the host's multicast route"
  bash "$work/run.sh" || status=$?
fi
echo "demo: finished in $(($(date +%s) - start)) s; daemon log $work/plumbd.log;" \
     "state (observations, calibration.json, exports, history) in $work/state"
if [[ $status -ne 0 ]]; then
  echo "demo: FAILED (status $status); the end of the daemon's log:" >&2
  tail -n 20 "$work/plumbd.log" >&2 || true
fi
exit $status
