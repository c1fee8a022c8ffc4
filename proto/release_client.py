#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
# A Python subscriber of plumbd's status and calibration built from one release's generated
# types (--types build/proto/released/<release>/python, or build/proto/python with
# --status-type status_v2_t): prints the same `key values` lines as release_client_main.cc.
"""release_client.py --types DIR --status-type status_t --url URL --status-channel C
                     --calibration-channel C --source NAME [--seconds S]"""
import argparse
import importlib
import sys
import time


def text(v):
    return "%.17g" % v if isinstance(v, float) else str(v)


def out(key, values):
    print(" ".join([key] + [text(v) for v in values]))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--types", required=True)
    ap.add_argument("--status-type", default="status_t")
    ap.add_argument("--url", required=True)
    ap.add_argument("--status-channel", required=True)
    ap.add_argument("--calibration-channel", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    sys.path.insert(0, args.types)
    import lcm  # noqa: E402  (PyPI lcm)
    status_type = getattr(importlib.import_module("plumb." + args.status_type), args.status_type)
    from plumb.calibration_t import calibration_t  # noqa: E402

    counts = {"status.decoded": 0, "status.undecodable": 0, "status.from_source": 0,
              "calibration.decoded": 0, "calibration.undecodable": 0}
    last = {}

    # decode() raises ValueError on a foreign fingerprint: a client that lets it escape from the
    # handler stops at the first such message; this one counts it and keeps listening.
    def on_status(channel, data):
        try:
            s = status_type.decode(data)
        except ValueError:
            counts["status.undecodable"] += 1
            return
        counts["status.decoded"] += 1
        if s.source == args.source:
            counts["status.from_source"] += 1
            last["status"] = s

    def on_calibration(channel, data):
        try:
            c = calibration_t.decode(data)
        except ValueError:
            counts["calibration.undecodable"] += 1
            return
        counts["calibration.decoded"] += 1
        last["calibration"] = c

    lc = lcm.LCM(args.url)
    lc.subscribe(args.status_channel, on_status).set_queue_capacity(1000)
    lc.subscribe(args.calibration_channel, on_calibration).set_queue_capacity(1000)
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        lc.handle_timeout(20)

    for key, n in counts.items():
        out(key, [n])
    s = last.get("status")
    if s is not None:
        out("status.source", [s.source])
        out("status.state", [s.state])
        out("status.instants_target", [s.instants_target])
        out("status.last_calibration_id", [s.last_calibration_id])
        out("status.camera_ids", s.camera_ids)
        out("status.frames", s.frames)
        out("status.drops", s.drops)
        out("status.deprecation_notice",
            [int(any(w.startswith("deprecated") for w in s.warnings))])
        if hasattr(s, "camera_state"):
            out("status.incomplete", s.incomplete)
            out("status.frame_rate_hz", s.frame_rate_hz)
            out("status.camera_state", s.camera_state)
    c = last.get("calibration")
    if c is not None:
        out("calibration.id", [c.calibration_id])
        out("calibration.status", [c.status])
        out("calibration.rms_px_overall", [c.rms_px_overall])
        out("calibration.camera_ids", [i.camera_id for i in c.intrinsics])
        out("calibration.K", [v for i in c.intrinsics for v in i.K])
        out("calibration.distortion", [v for i in c.intrinsics for v in i.distortion])
        out("calibration.q_cam_from_world", [v for p in c.poses for v in p.q_cam_from_world])
        out("calibration.t_cam_from_world", [v for p in c.poses for v in p.t_cam_from_world])
    return 0


if __name__ == "__main__":
    sys.exit(main())
