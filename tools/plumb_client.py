#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
# Example LCM client of plumbd: subscribes to PLUMB_CALIBRATION, prints each camera's K and pose,
# and optionally the error of each camera against a ground-truth JSON (e.g. the simulator's); or
# sends plumbd one command signed with the room's key (--command, --key).
"""Receive plumb calibrations over LCM, or send plumbd a signed command.

  plumb_client.py [--url URL] [--channel PLUMB_CALIBRATION] [--count N] [--timeout S]
                  [--ground-truth truth.json] [--types build/proto/python] [--json]
  plumb_client.py --command start|stop|solve|reset|status --key FILE [--argument A]
                  [--target NAME] [--url URL] [--timeout S]

--command signs a command_t with HMAC-SHA256 (the key file of plumbd's security.key_file, which
must not be readable by group or others) in a signed_message_t on PLUMB_COMMAND_SIGNED, and
prints the status_v3_t that answers it (exit 1 when refused or unanswered).

The ground truth is a JSON file with a list `cameras` of {id, K (3x3), dist (k1 k2 p1 p2 k3),
R_cam_from_world (3x3), t_cam_from_world (3)}: plumb's CALIB.json, or the ground truth that
`plumb simulate` writes. Poses are compared directly (plumb's world frame is the simulator's:
origin at the fixed point, +Z up, +X towards the first camera; its vertical is estimated from
the mean hanging direction, so a short swing tilts it by a degree or so) and relative to the
first camera (rotation, and the baseline in the first camera's frame), which is gauge-free.
Exit status: 0 when N calibrations arrived (and, with --max-*-error, every error is within
bounds), 1 otherwise.
"""
import argparse
import hashlib
import hmac
import json
import math
import os
import stat
import struct
import sys
import time


def find_types(explicit):
    """Adds the lcm-gen Python types (package `plumb`) to sys.path."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [explicit] if explicit else []
    candidates += [os.environ.get("PLUMB_LCM_PYTHON", "")]
    root = os.path.dirname(here)
    for build in sorted(os.listdir(root)) if os.path.isdir(root) else []:
        if build.startswith("build"):
            candidates.append(os.path.join(root, build, "proto", "python"))
    for c in candidates:
        if c and os.path.isfile(os.path.join(c, "plumb", "calibration_t.py")):
            sys.path.insert(0, c)
            return c
    sys.exit("plumb_client: cannot find the generated Python LCM types (pass --types DIR, "
             "e.g. build/proto/python)")


def quat_to_matrix(q):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def rotation_angle_deg(r):
    c = (r[0][0] + r[1][1] + r[2][2] - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def centre(r, t):
    """Camera centre in the world: -R^T t."""
    return [-x for x in matvec(transpose(r), t)]


def load_truth(path):
    with open(path) as f:
        data = json.load(f)
    cams = data["cameras"] if isinstance(data, dict) else data
    truth = {}
    for c in cams:
        cid = str(c["id"])
        K = c["K"]
        if len(K) == 9:
            K = [K[0:3], K[3:6], K[6:9]]
        R = c["R_cam_from_world"]
        if len(R) == 9:
            R = [R[0:3], R[3:6], R[6:9]]
        truth[cid] = {"K": K, "dist": c.get("dist", [0] * 5), "R": R,
                      "t": c["t_cam_from_world"]}
    return truth


def describe(msg, truth, show):
    """Prints the calibration and returns the error summary (or None without ground truth)."""
    status = {0: "ok", 1: "with warnings", 2: "FAILED"}.get(msg.status, "?")
    print("calibration %d (%s): %d cameras, %d instants, %d observations, rms %.3f px, "
          "bead spacing error %.3f%% (%.2f mm)" % (
              msg.calibration_id, status, msg.num_cameras, msg.num_instants,
              msg.num_observations, msg.rms_px_overall, msg.bead_spacing_error_pct,
              msg.bead_spacing_error_mm))
    print("  world frame: %s" % msg.world_frame)
    for w in msg.warnings:
        print("  warning: %s" % w)
    cams = []
    for i in range(msg.num_cameras):
        intr, pose = msg.intrinsics[i], msg.poses[i]
        K = [list(intr.K[0:3]), list(intr.K[3:6]), list(intr.K[6:9])]
        R = quat_to_matrix(pose.q_cam_from_world)
        t = list(pose.t_cam_from_world)
        cams.append((intr.camera_id, K, list(intr.distortion), R, t, msg.rms_px[i]))
        if show:
            print("  %s  %dx%d  rms %.3f px" % (intr.camera_id, intr.width, intr.height,
                                                msg.rms_px[i]))
            for r in range(3):
                print("    K  [%10.3f %10.3f %10.3f]   R [%8.5f %8.5f %8.5f]  t %9.5f m" % (
                    K[r][0], K[r][1], K[r][2], R[r][0], R[r][1], R[r][2], t[r]))
            print("    dist [%s]  (%s)" % (" ".join("%.5f" % d for d in intr.distortion),
                                          intr.distortion_model))
    if not truth:
        return None
    print("  error against the ground truth:")
    print("    %-10s %8s %8s %8s %8s %9s %10s %9s %10s" % (
        "camera", "fx %", "fy %", "cx px", "cy px", "rot deg", "pos mm", "relR deg",
        "relpos mm"))
    ref = None
    worst = {"focal_pct": 0.0, "pp_px": 0.0, "rot_deg": 0.0, "pos_mm": 0.0, "rel_rot_deg": 0.0,
             "rel_pos_mm": 0.0}
    matched = 0
    for cid, K, dist, R, t, rms in cams:
        if cid not in truth:
            print("    %-10s not in the ground truth" % cid)
            continue
        g = truth[cid]
        matched += 1
        efx = 100.0 * (K[0][0] - g["K"][0][0]) / g["K"][0][0]
        efy = 100.0 * (K[1][1] - g["K"][1][1]) / g["K"][1][1]
        ecx = K[0][2] - g["K"][0][2]
        ecy = K[1][2] - g["K"][1][2]
        erot = rotation_angle_deg(matmul(R, transpose(g["R"])))
        c_est, c_true = centre(R, t), centre(g["R"], g["t"])
        epos = 1000.0 * math.dist(c_est, c_true)
        # Relative to the first camera: independent of the world frame's definition.
        if ref is None:
            ref = (R, c_est, g["R"], c_true)
            erel_rot, erel_pos = 0.0, 0.0
        else:
            r_rel_est = matmul(R, transpose(ref[0]))
            r_rel_true = matmul(g["R"], transpose(ref[2]))
            erel_rot = rotation_angle_deg(matmul(r_rel_est, transpose(r_rel_true)))
            # The baseline from the first camera, in the first camera's frame.
            d_est = matvec(ref[0], [a - b for a, b in zip(c_est, ref[1])])
            d_true = matvec(ref[2], [a - b for a, b in zip(c_true, ref[3])])
            erel_pos = 1000.0 * math.dist(d_est, d_true)
        print("    %-10s %8.3f %8.3f %8.2f %8.2f %9.4f %10.2f %9.4f %10.2f" % (
            cid, efx, efy, ecx, ecy, erot, epos, erel_rot, erel_pos))
        worst["focal_pct"] = max(worst["focal_pct"], abs(efx), abs(efy))
        worst["pp_px"] = max(worst["pp_px"], abs(ecx), abs(ecy))
        worst["rot_deg"] = max(worst["rot_deg"], erot)
        worst["pos_mm"] = max(worst["pos_mm"], epos)
        worst["rel_rot_deg"] = max(worst["rel_rot_deg"], erel_rot)
        worst["rel_pos_mm"] = max(worst["rel_pos_mm"], erel_pos)
    worst["matched"] = matched
    print("  worst: focal %.3f %%, principal point %.2f px, rotation %.4f deg, position %.2f mm "
          "(relative: %.4f deg, %.2f mm)" % (worst["focal_pct"], worst["pp_px"], worst["rot_deg"],
                                             worst["pos_mm"], worst["rel_rot_deg"],
                                             worst["rel_pos_mm"]))
    return worst


COMMANDS = {"start": 1, "stop": 2, "solve": 3, "reset": 4, "status": 5}


def load_key(path):
    """The key of a key file as plumbd reads it: (key id, key bytes); exits when unsafe."""
    st = os.stat(path)
    if st.st_mode & 0o077:
        sys.exit("plumb_client: key file %s has mode %04o: group or others may read or write it; "
                 "refused (chmod 600 %s)" % (path, stat.S_IMODE(st.st_mode), path))
    with open(path, "rb") as f:
        key = f.read().rstrip()
    if len(key) < 16:
        sys.exit("plumb_client: key file %s: %d bytes of key, at least 16 needed" % (path, len(key)))
    return hashlib.sha256(key).hexdigest()[:16], key


def sign(key_id, key, payload):
    """A signed_message_t around the encoded message `payload` (daemon/signed_message.h)."""
    from plumb import signed_message_t  # noqa: E402
    m = signed_message_t()
    m.type_fingerprint = struct.unpack(">q", payload[:8])[0]
    m.key_id = key_id
    m.timestamp_ns = time.time_ns()
    m.nonce = os.urandom(16)
    m.payload_size = len(payload)
    m.payload = payload
    kid = key_id.encode()
    mac_input = (b"plumb-signed-message-v1\0" + struct.pack(">q", m.type_fingerprint) +
                 struct.pack(">I", len(kid)) + kid + struct.pack(">q", m.timestamp_ns) + m.nonce +
                 struct.pack(">I", len(payload)) + payload)
    m.mac = hmac.new(key, mac_input, hashlib.sha256).digest()
    return m.encode()


def send_command(args):
    """Sends one signed command and prints the status that answers it."""
    import lcm  # noqa: E402  (PyPI lcm)
    from plumb import command_t, status_v3_t  # noqa: E402
    key_id, key = load_key(args.key)
    c = command_t()
    c.utime = time.time_ns() // 1000
    c.request_id = int.from_bytes(os.urandom(4), "big") & 0x7fffffff
    c.target = args.target
    c.command = COMMANDS[args.command]
    c.argument = args.argument
    payload = c.encode()
    tag = "request %d:" % c.request_id
    reply = []

    def on_status(channel, data):
        try:
            st = status_v3_t.decode(data)
        except Exception:
            return
        if tag in st.message and (not args.target or st.source == args.target) and not reply:
            reply.append(st)

    lc = lcm.LCM(args.url)
    lc.subscribe("PLUMB_STATUS_V3", on_status).set_queue_capacity(1000)
    deadline = time.monotonic() + min(args.timeout, 30.0)
    next_send = 0.0
    while not reply and time.monotonic() < deadline:
        if time.monotonic() >= next_send:  # UDP may drop a datagram: again, with a new nonce.
            lc.publish("PLUMB_COMMAND_SIGNED", sign(key_id, key, payload))
            next_send = time.monotonic() + 0.5
        lc.handle_timeout(50)
    if not reply:
        print("plumb_client: no answer to '%s' (is plumbd running, with key %s?)" % (
            args.command, key_id), file=sys.stderr)
        return 1
    st = reply[0]
    states = {0: "idle", 1: "collecting", 2: "solving", 3: "publishing", 4: "error"}
    print("%s: %s (%s)" % (st.source, states.get(st.state, "?"), st.message))
    print("  refused: unsigned %d, bad signature %d, wrong key %d, replayed %d, stale %d, "
          "malformed %d" % (st.refused_unsigned, st.refused_bad_signature, st.refused_wrong_key,
                            st.refused_replayed, st.refused_stale, st.refused_malformed))
    return 1 if "refused" in st.message.split(tag, 1)[1] else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304")
    ap.add_argument("--channel", default="PLUMB_CALIBRATION")
    ap.add_argument("--count", type=int, default=1, help="calibrations to receive, then exit")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds to wait in all")
    ap.add_argument("--min-id", type=int, default=-1, help="ignore calibration ids <= this")
    ap.add_argument("--ground-truth", help="JSON with the true cameras")
    ap.add_argument("--types", help="folder of the generated Python types (package plumb)")
    ap.add_argument("--quiet", action="store_true", help="do not print K and the poses")
    ap.add_argument("--progress", action="store_true",
                    help="also print plumbd's progress and fault counters (status_v4_t, or "
                    "status_v2_t on an older plumbd's channel) every few seconds")
    ap.add_argument("--status-channel", default="PLUMB_STATUS_V4")
    ap.add_argument("--json", help="also write the last calibration and its errors here")
    ap.add_argument("--max-focal-error-pct", type=float)
    ap.add_argument("--max-position-error-mm", type=float)
    ap.add_argument("--max-rotation-error-deg", type=float)
    ap.add_argument("--max-relative-position-error-mm", type=float,
                    help="bound on the baselines from the first camera (gauge-free)")
    ap.add_argument("--max-relative-rotation-error-deg", type=float)
    ap.add_argument("--command", choices=sorted(COMMANDS), help="send this command, signed")
    ap.add_argument("--key", help="the key file to sign --command with")
    ap.add_argument("--argument", default="", help="the command's argument (start: hanging)")
    ap.add_argument("--target", default="", help="the daemon instance (default: every one)")
    args = ap.parse_args()

    find_types(args.types)
    if args.command:
        if not args.key:
            ap.error("--command needs --key (unsigned LCM commands are not obeyed)")
        return send_command(args)
    import lcm  # noqa: E402  (PyPI lcm)
    from plumb import calibration_t, status_v2_t, status_v4_t  # noqa: E402

    truth = load_truth(args.ground_truth) if args.ground_truth else None
    received = []

    def on_message(channel, data):
        try:
            msg = calibration_t.decode(data)
        except Exception as e:  # A foreign or damaged packet: say so, keep listening.
            print("plumb_client: ignored an undecodable message on %s: %s" % (channel, e),
                  file=sys.stderr)
            return
        if msg.calibration_id <= args.min_id:
            return
        if any(r[0].calibration_id == msg.calibration_id for r in received):
            return  # A periodic republication of one already shown.
        worst = describe(msg, truth, not args.quiet)
        sys.stdout.flush()
        received.append((msg, worst))

    states = {0: "idle", 1: "collecting", 2: "solving", 3: "publishing", 4: "error"}
    last_progress = {"t": 0.0, "state": None}

    def on_status(channel, data):
        st = None
        for status_type in (status_v4_t, status_v2_t):
            try:
                st = status_type.decode(data)
                break
            except Exception:  # Another layout's fingerprint: try the next one.
                continue
        if st is None:
            return
        now = time.monotonic()
        if st.state == last_progress["state"] and now - last_progress["t"] < 3.0:
            return
        last_progress.update(t=now, state=st.state)
        least = min(st.observations) if st.num_cameras else 0
        print("  [%s] %s: %d instants, fewest per camera %d of %d, drops %d, %s" % (
            st.source, states.get(st.state, "?"), st.instants_collected, least,
            st.instants_target, sum(st.drops), st.message))
        if hasattr(st, "lcm_receive_drops"):
            lost = [st.camera_ids[i] for i in range(st.num_cameras) if st.lost_since_utime[i]]
            print("    faults: clock steps back %d / forward %d, stalled %d, offset %d, "
                  "waiting dropped %d, LCM receive drops %d, reopens %d, lost now: %s" % (
                      st.clock_steps_back, st.clock_steps_forward, st.clock_stalled,
                      st.clock_offset, st.waiting_dropped, st.lcm_receive_drops,
                      sum(st.reopens), ", ".join(lost) or "none"))
        sys.stdout.flush()

    lc = lcm.LCM(args.url)
    if args.progress:
        lc.subscribe(args.status_channel, on_status)
    # LCM keeps 30 messages per subscription by default; calibrations are rare, but be generous.
    lc.subscribe(args.channel, on_message).set_queue_capacity(100)
    deadline = time.monotonic() + args.timeout
    while len(received) < args.count and time.monotonic() < deadline:
        lc.handle_timeout(100)
    if len(received) < args.count:
        print("plumb_client: %d of %d calibrations received within %.0f s" % (
            len(received), args.count, args.timeout), file=sys.stderr)
        return 1
    msg, worst = received[-1]
    if args.json:
        out = {"calibration_id": msg.calibration_id, "status": msg.status,
               "rms_px": msg.rms_px_overall, "num_cameras": msg.num_cameras,
               "num_instants": msg.num_instants, "errors": worst}
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    if msg.status == calibration_t.STATUS_FAILED:
        return 1
    if worst is not None:
        bad = []
        if worst["matched"] == 0:
            bad.append("no camera matched the ground truth")
        if args.max_focal_error_pct is not None and worst["focal_pct"] > args.max_focal_error_pct:
            bad.append("focal error %.3f %%" % worst["focal_pct"])
        if args.max_position_error_mm is not None and worst["pos_mm"] > args.max_position_error_mm:
            bad.append("position error %.2f mm" % worst["pos_mm"])
        if (args.max_rotation_error_deg is not None
                and worst["rot_deg"] > args.max_rotation_error_deg):
            bad.append("rotation error %.4f deg" % worst["rot_deg"])
        if (args.max_relative_position_error_mm is not None
                and worst["rel_pos_mm"] > args.max_relative_position_error_mm):
            bad.append("relative position error %.2f mm" % worst["rel_pos_mm"])
        if (args.max_relative_rotation_error_deg is not None
                and worst["rel_rot_deg"] > args.max_relative_rotation_error_deg):
            bad.append("relative rotation error %.4f deg" % worst["rel_rot_deg"])
        if bad:
            print("plumb_client: outside the bounds: " + ", ".join(bad), file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
