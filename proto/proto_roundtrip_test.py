#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
# Decodes the bytes that the C++ types encoded (proto_write_samples) with the Python types that
# lcm-gen made, running on PyPI's lcm, and checks every field value of proto_samples.h.
import argparse
import math
import os
import subprocess
import sys
import tempfile


def check(cond, what):
    if not cond:
        print("FAIL:", what)
        sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--writer", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--workdir", required=True)
    args = ap.parse_args()
    sys.path.insert(0, args.types)
    import lcm  # noqa: F401  (the PyPI runtime must import)
    from plumb import (bead_observation_t, calibration_t, camera_intrinsics_t, camera_pose_t,
                       command_t, status_t, status_v2_t, status_v4_t)

    with tempfile.TemporaryDirectory(dir=args.workdir) as d:
        subprocess.run([args.writer, d], check=True)

        def load(name):
            with open(os.path.join(d, name + ".bin"), "rb") as f:
                return f.read()

        c = calibration_t.decode(load("calibration_t"))
        check(c.calibration_id == 42, "calibration_id")
        check(c.num_cameras == 3 and len(c.intrinsics) == 3, "num_cameras")
        check(c.intrinsics[2].camera_id == "cam2", "intrinsics camera_id")
        check(c.intrinsics[2].K[0] == 1002.0 and c.intrinsics[0].K[1] == 0.25, "K")
        check(list(c.intrinsics[1].distortion) == [-0.2, 0.05, 0.001, -0.002, 0.0], "distortion")
        check(c.poses[1].t_cam_from_world[0] == 0.1, "pose translation")
        check(abs(c.poses[1].covariance[7] - 2e-6) < 1e-18, "pose covariance")
        check([list(p) for p in c.fixed_points_world] == [[0, 0, 0], [0.5, -0.25, 0.125]],
              "fixed points")
        check(c.status == calibration_t.STATUS_WARNINGS, "status")
        check(list(c.warnings) == ["cam2: weak coverage (38% of the image)"], "warnings")

        b = bead_observation_t.decode(load("bead_observation_t"))
        check(b.camera_id == "cam7" and b.source == "capture-host-a", "camera/source")
        check(b.frame_sequence == 123456789 and b.timestamp_ns == 1700000000000777001, "seq/ts")
        check(list(b.bead_index) == [0, 1, 3, 4], "bead_index")
        check(list(b.u) == [100.5, 200.25, 300.125, 400.0625], "u")
        check(all(math.isclose(a, e, rel_tol=1e-6) for a, e in zip(b.sigma_px, [0.05, 0.04, 0.06, 0.05])),
              "sigma_px")

        s = status_t.decode(load("status_t"))
        check(s.state == status_t.STATE_COLLECTING, "state")
        check(list(s.camera_ids) == ["cam0", "cam1"] and list(s.drops) == [0, 2], "per camera")
        check(s.bad_messages == 3, "bad_messages")

        s2 = status_v2_t.decode(load("status_v2_t"))
        check(s2.state == status_v2_t.STATE_COLLECTING, "v2 state")
        check(list(s2.incomplete) == [0, 1] and list(s2.camera_state) == [1, 2], "v2 per camera")
        check(math.isclose(s2.frame_rate_hz[1], 59.9, rel_tol=1e-6), "v2 frame_rate_hz")
        check(status_v2_t._get_packed_fingerprint() != status_t._get_packed_fingerprint(),
              "status_t and status_v2_t fingerprints differ")

        s4 = status_v4_t.decode(load("status_v4_t"))
        check(list(s4.camera_state) == [1, 2] and s4.refused_replayed == 2, "v4 v3's fields")
        check(s4.clock_steps_back == 1 and s4.clock_stalled == 12 and s4.lcm_receive_drops == 17,
              "v4 fault counters")
        check(list(s4.reopens) == [0, 2] and list(s4.lost_since_utime) == [0, 1700000000000000],
              "v4 per camera")

        m = command_t.decode(load("command_t"))
        check(m.command == command_t.SOLVE and m.request_id == 77, "command")

        i = camera_intrinsics_t.decode(load("camera_intrinsics_t"))
        check(i.camera_id == "cam5" and i.width == 1280 and i.distortion_model == "opencv", "intr")
        p = camera_pose_t.decode(load("camera_pose_t"))
        check(list(p.q_cam_from_world) == [0.5, 0.5, -0.5, 0.5], "quaternion")

        try:
            status_t.decode(load("command_t"))
            check(False, "a command_t decoded as status_t")
        except ValueError:
            pass
    print("OK: Python decoded every C++-encoded plumb type")


if __name__ == "__main__":
    main()
