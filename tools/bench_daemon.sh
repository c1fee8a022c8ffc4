#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Benchmark of plumbd, printing two tables:
#  1. throughput with the synthetic backend: 8 and 16 cameras at 1280x1024, 60 fps, tracker in
#     ROI mode, role all (capture -> LCM -> solver in one process): instants/s and frames/s
#     collected, CPU use of plumbd (of 2 cores), frames dropped, and "used %" (a camera's frames
#     that ended in a dataset instant where it saw >= min_beads beads, per frame received). Paced at the frame rate
#     ("realtime", what a capture room does) and unpaced ("max", as fast as the machine tracks
#     and collects). The renderer is excluded: the synthetic renderer draws every frame inside
#     plumbd (~2 ms of CPU per 1280x1024 camera-frame, so 16 x 60 renders/s alone need more than
#     2 cores), while a real camera delivers frames for free. The backend option
#     prerender_frames=N makes each camera render its first N frames once and then loop their
#     images (sequence numbers, stamps and pacing continue), so the rows measure plumbd's own
#     pipeline: grab threads, tracker ROI mode, LCM, collector. The string jumps back every N
#     frames (the tracker re-acquires it there; "used %" shows it keeps up). The first loop is
#     still rendered live, inside the warm-up. N x cameras x 1.25 MiB must stay within the
#     backend's 2 GiB bound (N <= 102 for 16 cameras). BENCH_LIVE=1 adds rows with the renderer
#     in the loop (every frame drawn), for comparison.
#  2. latency from the `solve` command to calibration_t received, for 8 cameras x 1500 instants
#     published to a solver instance (geometric simulation, 0.3 px noise).
# Everything runs in a private network namespace (LCM over loopback multicast).
#   PLUMB_BUILD_DIR  build folder (default: build/)   BENCH_SECONDS  measuring window (default 20)
#   BENCH_PRERENDER  frames each camera loops (default 60, 1 s at 60 fps)
#   BENCH_LIVE       1: also rows with every frame rendered (default 0)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${PLUMB_BUILD_DIR:-$root/build}"
seconds="${BENCH_SECONDS:-20}"
prerender="${BENCH_PRERENDER:-60}"
live="${BENCH_LIVE:-0}"
python="$root/.venv/bin/python"
if [[ "${PLUMB_BENCH_INSIDE:-0}" != 1 ]]; then
  "$root/tools/setup.sh"
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$build" -j "$(nproc)" --target plumbd plumb >/dev/null
  if [[ $(id -u) -eq 0 ]]; then ns=(unshare -n); else ns=(unshare -rn); fi
  exec env PLUMB_BENCH_INSIDE=1 "${ns[@]}" bash "$0" "$@"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo

work="$root/out/bench_daemon"
rm -rf "$work"
mkdir -p "$work"
helper="$work/helper.py"
cat >"$helper" <<'EOF'
import csv, json, os, sys, time
sys.path.insert(0, os.environ["PLUMB_LCM_PYTHON"])
import lcm
from plumb import bead_observation_t, calibration_t, command_t, status_v2_t
URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"

def cpu_seconds(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

def throughput(pid, warmup, window):
    """Samples plumbd's status_v2_t: instants, frames and drops over `window` seconds."""
    lc = lcm.LCM(URL)
    last = {}
    def on_status(ch, data):
        s = status_v2_t.decode(data)
        last["s"] = s
    lc.subscribe("PLUMB_STATUS_V2", on_status).set_queue_capacity(1000)
    def sample():
        # The socket buffered every status (and observation) since the last call: drain it,
        # then take a status sent from now on, and time the counts by its own utime.
        while lc.handle_timeout(0) > 0:
            pass
        last.pop("s", None)
        end = time.monotonic() + 3
        while "s" not in last and time.monotonic() < end:
            lc.handle_timeout(50)
        s = last["s"]
        return (s.utime * 1e-6, cpu_seconds(pid), s.instants_collected, sum(s.frames),
                sum(s.drops), s.num_cameras, sum(s.observations))
    time.sleep(warmup)
    a = sample()
    time.sleep(window)
    b = sample()
    dt = b[0] - a[0]
    return {"instants_per_s": (b[2] - a[2]) / dt, "frames_per_s": (b[3] - a[3]) / dt,
            "cpu_pct": 100.0 * (b[1] - a[1]) / dt, "drops": b[4] - a[4],
            "drop_pct": 100.0 * (b[4] - a[4]) / max(1, (b[3] - a[3]) + (b[4] - a[4])),
            "cameras": b[5], "seconds": dt,
            "used_pct": 100.0 * (b[6] - a[6]) / max(1, b[3] - a[3])}

def latency(obs_csv, repeats):
    """Publishes every observation of OBS.csv, then times solve -> calibration_t."""
    rows = {}
    with open(obs_csv) as f:
        for r in csv.DictReader(f):
            key = (int(r["instant"]), r["camera"])
            rows.setdefault(key, []).append(r)
    msgs = []
    for (instant, cam), beads in sorted(rows.items(), key=lambda kv: int(kv[1][0]["time_ns"])):
        m = bead_observation_t()
        m.utime = 0
        m.camera_id = cam
        m.source = "bench"
        m.frame_sequence = instant
        m.timestamp_ns = int(beads[0]["time_ns"])
        m.hanging = int(beads[0].get("hanging") or 0)
        m.num_beads = len(beads)
        m.bead_index = [int(b["bead"]) for b in beads]
        m.u = [float(b["u"]) for b in beads]
        m.v = [float(b["v"]) for b in beads]
        m.sigma_px = [0.3] * len(beads)
        m.quality = [1.0] * len(beads)
        msgs.append(m.encode())
    lc = lcm.LCM(URL)
    got = {}
    def on_cal(ch, data):
        c = calibration_t.decode(data)
        got.setdefault(c.calibration_id, (time.monotonic(), c))
    states = {}
    def on_status(ch, data):
        s = status_v2_t.decode(data)
        states["s"] = s
    lc.subscribe("PLUMB_CALIBRATION", on_cal).set_queue_capacity(100)
    lc.subscribe("PLUMB_STATUS_V2", on_status).set_queue_capacity(1000)
    def command(c, rid):
        m = command_t(); m.utime = 0; m.request_id = rid; m.target = ""; m.command = c
        m.argument = ""
        lc.publish("PLUMB_COMMAND", m.encode())
    results = []
    for rep in range(repeats):
        command(command_t.RESET, 100 + rep)
        command(command_t.START, 200 + rep)
        lc.handle_timeout(300)
        for i, b in enumerate(msgs):
            lc.publish("PLUMB_OBSERVATIONS", b)
            if i % 200 == 0:
                lc.handle_timeout(1)
        # Wait until every observation arrived (frames = observations received, role solver).
        end = time.monotonic() + 30
        while time.monotonic() < end:
            lc.handle_timeout(50)
            s = states.get("s")
            if s and sum(s.frames) >= len(msgs):
                break
        before = max(got) if got else -1
        t0 = time.monotonic()
        command(command_t.SOLVE, 300 + rep)
        while time.monotonic() - t0 < 120 and (not got or max(got) <= before):
            lc.handle_timeout(10)
        if not got or max(got) <= before:
            results.append({"latency_s": None})
            continue
        t1, c = got[max(got)]
        results.append({"latency_s": t1 - t0, "status": c.status, "instants": c.num_instants,
                        "observations": c.num_observations, "rms_px": c.rms_px_overall,
                        "cameras": c.num_cameras, "messages": len(msgs)})
    return results

if __name__ == "__main__":
    if sys.argv[1] == "throughput":
        print(json.dumps(throughput(int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]))))
    else:
        print(json.dumps(latency(sys.argv[2], int(sys.argv[3]))))
EOF
export PLUMB_LCM_PYTHON="$build/proto/python"

room_yaml() {  # cameras fps
  sed -e "s/^  count: 8 /  count: $1 /" -e "s/^  frame_rate_hz: 30 /  frame_rate_hz: $2 /" \
      -e "s/^  exposure_us: 3000 /  exposure_us: 1000 /" \
      "$root/capture/synthetic/rooms/default.yaml" >"$work/room_$1.yaml"
  grep -q "count: $1 " "$work/room_$1.yaml" && grep -q "frame_rate_hz: $2 " "$work/room_$1.yaml"
}

results="$work/throughput.txt"
: >"$results"
renders=(loop)
[[ $live == 1 ]] && renders+=(live)
for cams in 8 16; do
  room_yaml "$cams" 60
  for render in "${renders[@]}"; do
    for mode in realtime max; do
      realtime=true
      [[ $mode == max ]] && realtime=false
      frames=$prerender
      [[ $render == live ]] && frames=0
      tag="${cams}_${mode}_$render"
      "$build/daemon/plumbd" --config default --state-dir "$work/state_$tag" \
          --set "backends.synthetic.room=$work/room_$cams.yaml" \
          --set "backends.synthetic.realtime=$realtime" \
          --set "backends.synthetic.prerender_frames=$frames" \
          --set collection.instants_per_camera=10000000 --set collection.max_instants=10000000 \
          --set collection.auto_solve=false --set log_level=warning \
          >"$work/plumbd_$tag.log" 2>&1 &
      pid=$!
      r=$("$python" "$helper" throughput "$pid" 5 "$seconds") || r='{}'
      kill -TERM "$pid"; wait "$pid" || true
      echo "$cams $mode $render $r" >>"$results"
    done
  done
done

echo
echo "plumbd throughput, synthetic backend, 1280x1024 MONO8 at 60 fps, role all, $(nproc) cores," \
     "${seconds} s window"
echo "render: loop = each camera's first $prerender frames rendered once, then looped" \
     "(renderer excluded); live = every frame drawn inside plumbd"
printf "%-8s %-9s %-7s %12s %12s %14s %10s %10s %8s\n" cameras mode render instants/s frames/s \
       "cpu % (1 core)" dropped "drop %" "used %"
while read -r cams mode render json; do
  "$python" - "$cams" "$mode" "$render" "$json" <<'EOF'
import json, sys
c, m, r, j = sys.argv[1], sys.argv[2], sys.argv[3], json.loads(sys.argv[4] or "{}")
if not j:
    print("%-8s %-9s %-7s %12s" % (c, m, r, "failed")); sys.exit()
print("%-8s %-9s %-7s %12.1f %12.1f %14.0f %10d %10.2f %8.1f" % (c, m, r, j["instants_per_s"],
      j["frames_per_s"], j["cpu_pct"], j["drops"], j["drop_pct"], j["used_pct"]))
EOF
done <"$results"

echo
echo "latency solve -> calibration_t received, 8 cameras x 1500 instants (solver role)"
"$build/tools/plumb" simulate --out "$work/sim1500" --frames 1500 --no-images --quiet >/dev/null
rig="$work/solver.yaml"
{
  echo "name: bench-solver"
  echo "role: solver"
  echo "log_level: warning"
  echo "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}"
  echo "collection: {auto_solve: false, instants_per_camera: 100000, max_instants: 100000}"
  # The helper publishes unsigned observations and commands, as a closed network may.
  echo "security: {control_socket: none, allow_unsigned_commands: true, allow_unsigned_observations: true}"
  echo "cameras:"
  for i in 0 1 2 3 4 5 6 7; do echo "  - {id: cam$i, image_size: [1280, 1024]}"; done
} >"$rig"
"$build/daemon/plumbd" --config "$rig" --state-dir "$work/state_latency" \
    >"$work/plumbd_latency.log" 2>&1 &
pid=$!
sleep 1
lat=$("$python" "$helper" latency "$work/sim1500/OBS_noisy.csv" 3) || lat='[]'
kill -TERM "$pid"; wait "$pid" || true
"$python" - "$lat" <<'EOF'
import json, sys
rows = json.loads(sys.argv[1])
print("%-6s %10s %10s %12s %10s %8s" % ("run", "latency s", "instants", "observations",
                                          "rms px", "status"))
for i, r in enumerate(rows):
    if r.get("latency_s") is None:
        print("%-6d %10s" % (i, "no answer")); continue
    print("%-6d %10.3f %10d %12d %10.3f %8d" % (i, r["latency_s"], r["instants"],
          r["observations"], r["rms_px"], r["status"]))
EOF
