#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Compares a CALIB.json with the ground_truth.json of `plumb simulate` and prints one row of
tools/rendered_table.sh's table (issue 11's numbers on rendered frames).

Per camera: fx fy cx cy against the truth, z^2 = (error / reported sd)^2; relative to camera 0
(gauge free): rotation (deg), centre position (mm), clock offset (us; the truth's clock_offset_ns
differences), line delay (relative error). The row: mean z^2 over fx fy cx cy of all cameras,
the worst focal and principal-point errors in % of the focal length, the worst relative
rotation and position, the worst offset error, the worst line-delay error; or the solve's
failure.

Usage: rendered_table.py CALIB.json ground_truth.json LABEL [--header]
"""
import json
import math
import sys

import numpy as np


def rotation_angle_deg(r):
    c = (np.trace(r) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def finite(v):
    """The number, or None for a missing, null or NaN value."""
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None


def center(r, t):
    return -r.T @ t


HEADER = (f"{'case':<28}{'rms px':>8}{'mean z2':>9}{'f %':>8}{'pp %f':>8}{'rot deg':>9}"
          f"{'pos mm':>8}{'offset us':>10}{'delay %':>9}")


def row(calib_path, truth_path, label):
    with open(calib_path) as f:
        calib = json.load(f)
    with open(truth_path) as f:
        truth = json.load(f)
    if not calib.get("success", False):
        return f"{label:<28}  failed: {calib.get('message', '')[:100]}"
    true_cams = {c["id"]: c for c in truth["cameras"]}
    cams = [c for c in calib["cameras"] if c.get("calibrated", False)]
    if len(cams) != len(true_cams):
        return f"{label:<28}  {len(cams)} of {len(true_cams)} cameras calibrated"
    z2, f_err, pp_err, rot, pos, off, delay = [], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ref = cams[0]
    tref = true_cams[ref["id"]]
    r_ref, t_ref = np.array(ref["R_cam_from_world"]), np.array(ref["t_cam_from_world"])
    tr_ref, tt_ref = np.array(tref["R_cam_from_world"]), np.array(tref["t_cam_from_world"])
    for c in cams:
        t = true_cams[c["id"]]
        k, tk = np.array(c["K"]), np.array(t["K"])
        est = [k[0, 0], k[1, 1], k[0, 2], k[1, 2]]
        tru = [tk[0, 0], tk[1, 1], tk[0, 2], tk[1, 2]]
        sd = [c["K_stddev"][n] for n in ("fx", "fy", "cx", "cy")]
        for e, v, s in zip(est, tru, sd):
            z2.append(((e - v) / s) ** 2 if s and s > 0 else float("inf"))
        f_err = max(f_err, 100 * abs(est[0] / tru[0] - 1), 100 * abs(est[1] / tru[1] - 1))
        pp_err = max(pp_err, 100 * abs(est[2] - tru[2]) / tru[0], 100 * abs(est[3] - tru[3]) / tru[1])
        r, tt = np.array(c["R_cam_from_world"]), np.array(c["t_cam_from_world"])
        tr, ttt = np.array(t["R_cam_from_world"]), np.array(t["t_cam_from_world"])
        # cam_from_ref, estimated and true; the centre of the camera in camera 0's frame.
        rel_r, true_rel_r = r @ r_ref.T, tr @ tr_ref.T
        rot = max(rot, rotation_angle_deg(rel_r @ true_rel_r.T))
        c_rel = r_ref @ (center(r, tt) - center(r_ref, t_ref))
        true_c_rel = tr_ref @ (center(tr, ttt) - center(tr_ref, tt_ref))
        pos = max(pos, 1000 * np.linalg.norm(c_rel - true_c_rel))
        # A frame stamped s was exposed (its centre) at s + clock_offset_ns of the truth; the
        # calibration puts it at s + time_offset_ns on its reference's clock: compare the
        # differences to camera 0.
        est_off, ref_off = finite(c.get("time_offset_ns")), finite(ref.get("time_offset_ns"))
        if est_off is not None and ref_off is not None:
            true_d = t["clock_offset_ns"] - tref["clock_offset_ns"]
            off = max(off, abs((est_off - ref_off) - true_d) / 1000)
        true_delay = t.get("line_delay_ns") or 0.0
        est_delay = finite(c.get("line_delay_ns"))
        if true_delay > 0 and est_delay is not None:
            delay = max(delay, 100 * abs(est_delay / true_delay - 1))
    return (f"{label:<28}{calib.get('rms_px', float('nan')):>8.3f}{np.mean(z2):>9.2f}{f_err:>8.3f}"
            f"{pp_err:>8.3f}{rot:>9.3f}{pos:>8.1f}{off:>10.1f}{delay:>9.2f}")


def main():
    args = [a for a in sys.argv[1:] if a != "--header"]
    if len(args) != 3:
        sys.exit(__doc__)
    if "--header" in sys.argv:
        print(HEADER)
    print(row(*args))


if __name__ == "__main__":
    main()
