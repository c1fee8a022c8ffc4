#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The errors of tracked bead centres against the exact ones of `plumb simulate`, along each
track: what tells a tracker's white noise (harmless: the solver's covariance knows it) from a
slow, systematic error (which moves the intrinsics and which no covariance sees).

Rows are matched by (camera, time_ns or instant, bead). Per camera and bead: the mean error
(a persistent bias), the rms, the scatter about the mean and the autocorrelation of the error
at lags 1..5 frames; then over all beads the rms of the error's slow part (its moving average
over --window frames on either side) next to what white noise of the same rms would leave
(rms / sqrt(2 window + 1)). With --split PREFIX it writes PREFIX_mean.csv, PREFIX_slow.csv and
PREFIX_fast.csv: the exact observations plus only that part of the error, for `plumb solve` to
show which part moves the calibration (tools/rendered_table.py compares the results with the
truth).

Usage: tracked_errors.py TRACKED.csv EXACT.csv [--window N] [--split PREFIX]
  (EXACT.csv: the OBS.csv of `plumb simulate`; TRACKED.csv: `plumb track` on its frames)
"""
import argparse
import csv

import numpy as np


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def key(row):
    return (row["camera"], int(row.get("time_ns") or row["instant"]), int(row["bead"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tracked")
    ap.add_argument("exact")
    ap.add_argument("--window", type=int, default=5)
    ap.add_argument("--split", default="")
    a = ap.parse_args()
    tracked = {key(r): (float(r["u"]), float(r["v"])) for r in load(a.tracked)}
    exact_rows = load(a.exact)
    tracks = {}
    for i, r in enumerate(exact_rows):
        k = key(r)
        if k in tracked:
            e = np.subtract(tracked[k], (float(r["u"]), float(r["v"])))
            tracks.setdefault((k[0], k[2]), []).append((k[1], i, e))
    print(f"tracked {len(tracked)}, exact {len(exact_rows)}, matched "
          f"{sum(len(t) for t in tracks.values())}")
    print(f"{'camera':<10}{'bead':>5}{'n':>6}{'mean u':>9}{'mean v':>9}{'rms':>8}{'scatter':>9}"
          "  autocorrelation at lags 1..5")
    parts = {"mean": {}, "slow": {}, "fast": {}}
    kernel = np.ones(2 * a.window + 1) / (2 * a.window + 1)
    everything = []
    for (camera, bead), items in sorted(tracks.items()):
        items.sort(key=lambda x: x[0])
        rows = [x[1] for x in items]
        e = np.array([x[2] for x in items])
        m = e.mean(0)
        d = e - m
        den = (d * d).sum()
        acf = [(d[lag:] * d[:-lag]).sum() / den if den > 0 and len(d) > lag else 0.0
               for lag in range(1, 6)]
        print(f"{camera:<10}{bead:>5}{len(e):>6}{m[0]:>9.4f}{m[1]:>9.4f}"
              f"{np.sqrt((e ** 2).sum(1).mean()):>8.4f}{np.sqrt((d ** 2).sum(1).mean()):>9.4f}  "
              + " ".join(f"{x:5.2f}" for x in acf))
        slow = np.c_[np.convolve(d[:, 0], kernel, "same"), np.convolve(d[:, 1], kernel, "same")]
        for j, i in enumerate(rows):
            parts["mean"][i] = m
            parts["slow"][i] = slow[j]
            parts["fast"][i] = d[j] - slow[j]
        everything.append(e)
    if not everything:
        print("no matched rows")
        return
    e = np.concatenate(everything)
    rms = np.sqrt((e ** 2).sum(1).mean())
    slow = np.array(list(parts["slow"].values()))
    print(f"all: rms {rms:.4f} px per point; slow part (+-{a.window} frames) "
          f"{np.sqrt((slow ** 2).sum(1).mean()):.4f} px, white noise would leave "
          f"{rms / np.sqrt(2 * a.window + 1):.4f} px")
    if a.split:
        for name, part in parts.items():
            with open(f"{a.split}_{name}.csv", "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(exact_rows[0].keys()))
                w.writeheader()
                for i, r in enumerate(exact_rows):
                    if i in part:
                        r = dict(r)
                        r["u"] = repr(float(r["u"]) + float(part[i][0]))
                        r["v"] = repr(float(r["v"]) + float(part[i][1]))
                        w.writerow(r)
        print(f"wrote {a.split}_mean.csv, {a.split}_slow.csv, {a.split}_fast.csv")


if __name__ == "__main__":
    main()
