#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Crash safety, repeated (issue 13): runs plumbd on a small synthetic room and SIGKILLs it at
# random points of collection, solving and publishing, restarting it each time. After every kill
# it checks the state directory as the kill left it:
#   - every observation that was in a log (current or archived) after the previous kill is still
#     there (compared by the bytes of each checksummed record),
#   - every record of every log passes its CRC-32C (a torn final record may be cut, nothing else),
#   - session.json, calibration.json, current/ and every history/<id>/ folder parse (JSON, YAML,
#     the one-record calibration.lcm), i.e. no half-written calibration or export file,
# and prints kills (by the phase plumbd was in), observations lost and corrupt files (each
# counted once, at the kill that made it; a diagnostics .log may be empty).
#
# Usage: tools/kill_test.sh [--build DIR] [--kills N] [--seed S] [--work DIR]
#   --build DIR  the built build folder with plumbd and plumb (default: build)
#   --kills N    kills (default 50)
#   --seed S     seed of the kill times (default 1)
#   --work DIR   scratch folder (default: DIR/kill-test)
# Runs in a private network namespace (LCM over loopback multicast, no cross-talk with other
# daemons). Exit status 1 when an observation was lost, a file was corrupt or nothing persisted.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
kills=50
seed=1
work=""
while (($#)); do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --kills) kills="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    -h|--help) sed -n '2,20p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "kill_test.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
build="$(cd "$build" && pwd)"
work="${work:-$build/kill-test}"
for exe in daemon/plumbd tools/plumb; do
  [[ -x "$build/$exe" ]] || { echo "kill_test.sh: $build/$exe is not built" >&2; exit 2; }
done
python=""
for p in "$root/.venv/bin/python" "$(command -v python3)"; do
  if [[ -x "$p" ]] && "$p" -c 'import yaml' 2>/dev/null; then python="$p"; break; fi
done
[[ -n "$python" ]] || { echo "kill_test.sh: needs python3 with PyYAML" >&2; exit 2; }

if [[ "${PLUMB_KILL_TEST_INSIDE:-0}" != 1 ]]; then
  if [[ $(id -u) -eq 0 ]]; then ns=(unshare -n); else ns=(unshare -rn); fi
  exec env PLUMB_KILL_TEST_INSIDE=1 "${ns[@]}" bash "$0" --build "$build" --kills "$kills" \
    --seed "$seed" --work "$work"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo

rm -rf "$work"
mkdir -p "$work"
exec "$python" - "$build" "$work" "$kills" "$seed" <<'EOF'
import glob, hashlib, json, os, random, signal, struct, subprocess, sys, time
import yaml

build, work, kills, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
plumbd, plumb = build + "/daemon/plumbd", build + "/tools/plumb"
state = work + "/state"
sock = work + "/plumbd.sock"
rng = random.Random(seed)

# A small room: 4 cameras of 640x480 at 30 fps, so that a collection takes ~2 s and a solve ~1 s.
room = {
    "seed": 3,
    "cameras": {"count": 4, "image_size": [640, 480], "focal_length_px": 650,
                "frame_rate_hz": 30, "exposure_us": 2000},
    "string": {"bead_distances_m": [0.25, 0.5, 0.75, 1.0], "bead_radius_m": 0.012},
    "hangings": [{"fixed_point_m": [0, 0, 2.5], "duration_s": 100000}],
}
with open(work + "/room.yaml", "w") as f:
    yaml.safe_dump(room, f)
config = {
    "name": "killtest", "role": "all", "state_directory": state, "log_level": "info",
    "status_period_s": 0.5,
    "lcm": {"url": "udpm://239.255.76.67:7667?ttl=0"},
    "string": {"bead_distances_m": [0.25, 0.5, 0.75, 1.0]},
    "backends": {"synthetic": {"room": work + "/room.yaml", "seed": 1, "realtime": "true"}},
    "cameras": [{"backend": "synthetic", "device": "*"}],
    "collection": {"instants_per_camera": 40, "min_beads": 3, "auto_solve": True,
                   "start_on_boot": True},
    "solver": {"distortion": "k1k2", "num_threads": 1, "max_iterations": 50},
    "publish": {"history": 5, "exports": ["opencv", "ros", "kalibr", "colmap"]},
    "persistence": {"fsync_every": 16, "fsync_interval_s": 0.2},
    "security": {"control_socket": sock},
}
with open(work + "/plumbd.yaml", "w") as f:
    yaml.safe_dump(config, f)

# --- The LCM log format with plumb's checksum events (daemon/event_log.h). ---
CRC_TABLE = []
for i in range(256):
    c = i
    for _ in range(8):
        c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
    CRC_TABLE.append(c)

def crc32c(b):
    c = 0xFFFFFFFF
    for x in b:
        c = CRC_TABLE[(c ^ x) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF

SUM = b"PLUMB_LOG_CRC32C"

def read_log(path):
    """(records, problems): records = [(event number, channel, data)] of the whole, checksummed
    records; problems = descriptions of anything but a torn final record."""
    b = open(path, "rb").read()
    events, pos = [], 0
    while pos + 28 <= len(b):
        sync, num, ts, clen, dlen = struct.unpack(">IqqII", b[pos:pos + 28])
        if sync != 0xEDA1DA01 or pos + 28 + clen + dlen > len(b):
            break
        ch = b[pos + 28:pos + 28 + clen]
        events.append((pos, pos + 28 + clen + dlen, num, ch, b[pos + 28 + clen:pos + 28 + clen + dlen]))
        pos += 28 + clen + dlen
    problems, records = [], []
    tail = len(b) - pos
    i = 0
    while i < len(events):
        begin, end, num, ch, data = events[i]
        if ch == SUM:
            problems.append("%s: orphan checksum at byte %d" % (path, begin))
            i += 1
            continue
        if i + 1 < len(events) and events[i + 1][3] == SUM:
            if struct.unpack(">I", events[i + 1][4])[0] != crc32c(b[begin:end]):
                problems.append("%s: event %d fails its checksum" % (path, num))
            else:
                records.append((num, ch, data))
            i += 2
            continue
        if i + 1 == len(events):
            tail += end - begin  # A whole event whose checksum was not written: a torn record.
        else:
            problems.append("%s: event %d has no checksum" % (path, num))
        i += 1
    return records, problems, tail

def observation_logs():
    return [p for p in [state + "/observations.lcmlog"] if os.path.exists(p)] + sorted(
        glob.glob(state + "/history/observations-*.lcmlog"))

def persisted():
    seen, problems, torn = set(), [], 0
    for p in observation_logs():
        records, bad, tail = read_log(p)
        problems += bad
        torn += tail > 0
        for num, ch, data in records:
            if ch == b"PLUMB_OBSERVATIONS":
                seen.add(hashlib.sha1(data).digest())
    return seen, problems, torn

def check_file(path):
    """None when `path` parses as what its name says, else the problem."""
    try:
        if path.endswith(".log"):
            # A diagnostics log (the report generator's report.html.log): text, and empty when
            # the generator had nothing to say.
            open(path, "rb").read().decode("utf-8", "replace")
            return None
        if os.path.getsize(path) == 0:
            return "empty"
        if path.endswith(".json"):
            json.load(open(path))
        elif path.endswith((".yaml", ".yml")):
            text = open(path).read()
            if text.startswith("%YAML:1.0"):  # OpenCV's FileStorage: its header, its tags
                # and its \' escapes in double-quoted strings are not YAML 1.1.
                text = text.split("\n", 1)[1].replace("!!opencv-matrix", "").replace("\\'", "'")
            yaml.safe_load(text)
        elif path.endswith(".lcm"):
            records, bad, tail = read_log(path)
            if bad or tail or len(records) != 1:
                return "not one whole record (%d records, %s, %d torn bytes)" % (
                    len(records), bad, tail)
        elif path.endswith(".txt"):
            open(path).read().encode()
    except Exception as e:  # noqa: BLE001 - any parse failure is the finding.
        return str(e).splitlines()[0]
    return None

def state_problems():
    problems, temporaries = [], 0
    for dirpath, dirnames, filenames in os.walk(state):
        # Folders being staged or removed (history/.staging-*, history/.removing-*): never read,
        # removed at the next start.
        hidden = [d for d in dirnames if d.startswith(".")]
        temporaries += len(hidden)
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        for name in filenames:
            path = os.path.join(dirpath, name)
            if ".tmp" in name:
                temporaries += 1  # A temporary of an atomic replace: never read by plumbd.
                continue
            if name.endswith(".lcmlog"):
                continue  # Checked record by record.
            why = check_file(path)
            if why:
                problems.append("%s: %s" % (os.path.relpath(path, state), why))
    cur = state + "/current"
    if os.path.islink(cur) and not os.path.isdir(cur):
        problems.append("current -> %s does not exist" % os.readlink(cur))
    if os.path.islink(cur) and not os.path.exists(cur + "/calibration.json"):
        problems.append("current has no calibration.json")
    return problems, temporaries

def ctl(*args):
    """The status line ("killtest: <state> (<message>)") of plumb ctl's answer, or ""."""
    r = subprocess.run([plumb, "ctl", *args, "--socket", sock, "--timeout", "2"],
                       capture_output=True, text=True, timeout=10)
    for line in r.stdout.splitlines() if r.returncode == 0 else []:
        if line.startswith("killtest: "):
            return line
    return ""

def phase_of(line):
    for p in ("collecting", "solving", "publishing", "idle", "error"):
        if line.startswith("killtest: " + p):
            return p
    return "?"

log = open(work + "/plumbd.log", "w")
def start():
    return subprocess.Popen([plumbd, "--config", work + "/plumbd.yaml"], stdout=log,
                            stderr=subprocess.STDOUT)

rows = {}
lost_total, corrupt_total, torn_total, temps_max = 0, 0, 0, 0
reported = set()
before, _, _ = persisted()
solve_s = 1.0
proc = start()
t_start = time.monotonic()
for k in range(kills):
    # The phase to hit this time; the kill comes at a random moment of it.
    target = rng.choice(["collecting", "collecting", "solving", "publishing", "any"])
    deadline = time.monotonic() + 20
    phase, line = "?", ""
    while time.monotonic() < deadline:
        line = ctl("status")
        phase = phase_of(line)
        if phase in ("idle", "error"):
            # Published (or killed before it could collect again): a new collection.
            ctl("reset")
            ctl("start")
            continue
        if target == "any" or phase == target or (target == "publishing" and phase == "solving"):
            break
        time.sleep(0.05)
    t0 = time.monotonic()
    if target == "collecting":
        time.sleep(rng.uniform(0.0, 1.5))
    elif target == "solving":
        time.sleep(rng.uniform(0.0, solve_s))
    elif target == "publishing":
        time.sleep(rng.uniform(0.8 * solve_s, 1.2 * solve_s))  # Around the end of the solve.
    else:
        time.sleep(rng.uniform(0.0, 3.0))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    key = target if target != "any" else "any (" + phase + ")"
    after, log_problems, torn = persisted()
    lost = len(before - after)
    files, temps = state_problems()
    # A corrupt file stays corrupt: count it at the kill that made it, not at every later one.
    problems = [p for p in log_problems + files if p not in reported]
    reported.update(problems)
    row = rows.setdefault(key, [0, 0, 0])
    row[0] += 1
    row[1] += lost
    row[2] += len(problems)
    lost_total += lost
    corrupt_total += len(problems)
    torn_total += torn
    temps_max = max(temps_max, temps)
    for p in problems:
        print("kill %d: corrupt: %s" % (k + 1, p), flush=True)
    if lost:
        print("kill %d: %d observations lost" % (k + 1, lost), flush=True)
    before = after
    # Learn the solve time from the daemon's own log ("solve 0.8 s").
    with open(work + "/plumbd.log") as f:
        for l in f:
            if "published:" in l and " solve " in l:
                try:
                    solve_s = float(l.rsplit(" solve ", 1)[1].split()[0])
                except ValueError:
                    pass
    print("\rkill %d/%d (%s)   " % (k + 1, kills, key), end="", flush=True)
    proc = start()
proc.send_signal(signal.SIGTERM)
try:
    proc.wait(timeout=10)
except subprocess.TimeoutExpired:
    proc.kill()
elapsed = time.monotonic() - t_start
with open(work + "/plumbd.log") as f:
    published = sum(1 for l in f if "published:" in l and "calibration" in l)
print()
print("%-22s %6s %18s %14s" % ("phase at kill", "kills", "observations lost", "corrupt files"))
for key in sorted(rows):
    print("%-22s %6d %18d %14d" % (key, *rows[key]))
print("%-22s %6d %18d %14d" % ("total", kills, lost_total, corrupt_total))
print("observations persisted at the end: %d; calibrations published: %d; torn final records "
      "cut: %d; temporaries left at most: %d; %.0f s" % (len(before), published, torn_total,
                                                        temps_max, elapsed))
if not before:
    # Nothing persisted means nothing was tested: plumbd did not collect (see plumbd.log).
    print("kill_test: no observation was ever persisted; see %s/plumbd.log" % work)
    sys.exit(1)
sys.exit(1 if lost_total or corrupt_total else 0)
EOF
