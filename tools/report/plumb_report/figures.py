# SPDX-License-Identifier: Apache-2.0
"""The report's plots (matplotlib, Agg backend), each returned as a data: URI of a PNG."""
import base64
import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import geometry  # noqa: E402

# The image grid of the solver's coverage check (solver/network/quality.h QualityOptions).
COVERAGE_COLS = 8
COVERAGE_ROWS = 6
DPI = 80


# At most this many beads are drawn one by one (residual vectors, the bead cap); the statistics
# and histograms use all of them.
MAX_DRAWN = 20000


def _Subset(n, limit=MAX_DRAWN):
    """Indices of at most `limit` of n items, the same on every run."""
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(0).choice(n, size=limit, replace=False))


def _Uri(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _Margins(left, right, bottom, top):
    """Fixed subplot margins (a tight layout costs a second draw of every figure)."""
    return dict(left=left, right=right, bottom=bottom, top=top)


def GridCoverage(uv, width, height, cols=COVERAGE_COLS, rows=COVERAGE_ROWS):
    """Fraction of the cells hit (the solver's GridCoverage: OpenCV pixel centres)."""
    cx = np.floor((uv[:, 0] + 0.5) * cols / width).astype(int)
    cy = np.floor((uv[:, 1] + 0.5) * rows / height).astype(int)
    ok = (cx >= 0) & (cy >= 0) & (cx < cols) & (cy < rows)
    hit = np.zeros((rows, cols), dtype=bool)
    hit[cy[ok], cx[ok]] = True
    return float(hit.mean())


def CoverageMap(cam, uv):
    """Beads per image cell (a fine grid), with the solver's coverage grid drawn over it."""
    fig, ax = plt.subplots(figsize=(4.0, 3.4), gridspec_kw=_Margins(0.16, 0.86, 0.14, 0.9))
    bins_x = 4 * COVERAGE_COLS
    bins_y = 4 * COVERAGE_ROWS
    counts, _, _ = np.histogram2d(
        uv[:, 0] + 0.5, uv[:, 1] + 0.5, bins=[bins_x, bins_y],
        range=[[0, cam.width], [0, cam.height]],
    )
    masked = np.ma.masked_equal(counts.T, 0)
    im = ax.imshow(
        masked, extent=[0, cam.width, cam.height, 0], cmap="viridis", interpolation="nearest",
        aspect="equal",
    )
    ax.set_facecolor("#f0f0f0")
    for i in range(1, COVERAGE_COLS):
        ax.axvline(i * cam.width / COVERAGE_COLS, color="#999", lw=0.6)
    for j in range(1, COVERAGE_ROWS):
        ax.axhline(j * cam.height / COVERAGE_ROWS, color="#999", lw=0.6)
    ax.set_xlim(0, cam.width)
    ax.set_ylim(cam.height, 0)
    ax.set_title("%s: beads per cell (grey: empty)" % cam.id, fontsize=9)
    ax.set_xlabel("u [px]", fontsize=8)
    ax.set_ylabel("v [px]", fontsize=8)
    ax.tick_params(labelsize=7)
    cb = fig.colorbar(im, cax=fig.add_axes([0.88, 0.14, 0.03, 0.76]))
    cb.ax.tick_params(labelsize=7)
    return _Uri(fig)


def _CellMeans(uv, residual, width, height, cols, rows, min_count=3):
    """Mean residual of the beads in each image cell that holds at least `min_count`."""
    cx = np.clip(np.floor((uv[:, 0] + 0.5) * cols / width).astype(int), 0, cols - 1)
    cy = np.clip(np.floor((uv[:, 1] + 0.5) * rows / height).astype(int), 0, rows - 1)
    cell = cy * cols + cx
    n = np.bincount(cell, minlength=cols * rows)
    mean_u = np.bincount(cell, weights=residual[:, 0], minlength=cols * rows)
    mean_v = np.bincount(cell, weights=residual[:, 1], minlength=cols * rows)
    keep = n >= min_count
    centres_u = (np.arange(cols * rows) % cols + 0.5) * width / cols - 0.5
    centres_v = (np.arange(cols * rows) // cols + 0.5) * height / rows - 0.5
    return (np.stack([centres_u[keep], centres_v[keep]], axis=1),
            np.stack([mean_u[keep] / n[keep], mean_v[keep] / n[keep]], axis=1))


def Residuals(cam, uv, residual, flagged):
    """Residual vectors over the image (each bead grey, cell means blue) and the |r| histogram."""
    fig, (ax, hx) = plt.subplots(
        1, 2, figsize=(8.0, 3.4),
        gridspec_kw=dict(_Margins(0.08, 0.98, 0.14, 0.9), width_ratios=[1.3, 1], wspace=0.25))
    ok = np.all(np.isfinite(residual), axis=1)
    good = ok & ~flagged
    norm = np.hypot(residual[:, 0], residual[:, 1])
    typical = float(np.sqrt(np.mean(norm[good] ** 2))) if np.any(good) else 1.0
    scale = 0.04 * max(cam.width, cam.height) / max(typical, 1e-9)
    if np.any(good):
        drawn = np.nonzero(good)[0][_Subset(int(good.sum()))]
        ax.quiver(uv[drawn, 0], uv[drawn, 1], residual[drawn, 0] * scale,
                  residual[drawn, 1] * scale, angles="xy", scale_units="xy", scale=1.0,
                  width=0.0015, color="#bbbbbb")
        centres, means = _CellMeans(uv[good], residual[good], cam.width, cam.height,
                                    2 * COVERAGE_COLS, 2 * COVERAGE_ROWS)
        cell_scale = 5.0 * scale
        ax.quiver(centres[:, 0], centres[:, 1], means[:, 0] * cell_scale,
                  means[:, 1] * cell_scale, angles="xy", scale_units="xy", scale=1.0,
                  width=0.004, color="#1f77b4")
    if np.any(ok & flagged):
        ax.scatter(uv[ok & flagged, 0], uv[ok & flagged, 1], s=14, c="red", marker="x",
                   label="flagged outlier")
        ax.legend(fontsize=7, loc="lower right")
    ax.set_xlim(0, cam.width)
    ax.set_ylim(cam.height, 0)
    ax.set_aspect("equal")
    ax.set_title("%s: residuals (grey x%.0f, cell means blue x%.0f)" % (cam.id, scale, 5 * scale),
                 fontsize=9)
    ax.set_xlabel("u [px]", fontsize=8)
    ax.set_ylabel("v [px]", fontsize=8)
    ax.tick_params(labelsize=7)
    if np.any(good):
        hx.hist(norm[good], bins=30, color="#1f77b4")
    hx.set_title("|residual| of %d beads, rms %.3f px" % (int(good.sum()), typical), fontsize=9)
    hx.set_xlabel("px", fontsize=8)
    hx.set_ylabel("beads", fontsize=8)
    hx.tick_params(labelsize=7)
    return _Uri(fig)


def DistortionCurve(cam):
    """Radial displacement in pixels from the principal point out to the farthest image corner."""
    corners = np.array(
        [[-0.5, -0.5], [cam.width - 0.5, -0.5], [-0.5, cam.height - 0.5],
         [cam.width - 0.5, cam.height - 0.5]]
    )
    r_max = float(np.max(np.linalg.norm(geometry.Undistort(cam.K, cam.dist, corners), axis=1)))
    r = np.linspace(0.0, r_max, 200)
    x = np.stack([r, np.zeros_like(r)], axis=1)
    radial_only = np.array([cam.dist[0], cam.dist[1], 0.0, 0.0, cam.dist[4]])
    distorted = geometry.Distort(cam.K, radial_only, x)[:, 0] - cam.K[0, 2]
    ideal = cam.K[0, 0] * r
    fig, ax = plt.subplots(figsize=(4.0, 3.4), gridspec_kw=_Margins(0.18, 0.96, 0.14, 0.9))
    ax.plot(ideal, distorted - ideal, color="#d62728")
    ax.axhline(0.0, color="#999", lw=0.6)
    ax.set_title("%s: radial distortion (k1 k2 k3)" % cam.id, fontsize=9)
    ax.set_xlabel("undistorted radius [px]", fontsize=8)
    ax.set_ylabel("displacement [px]", fontsize=8)
    ax.tick_params(labelsize=7)
    return _Uri(fig)


def _Frustum(cam, depth):
    """World coordinates of the camera centre and the 4 image corners at `depth` metres."""
    corners = np.array(
        [[0, 0], [cam.width, 0], [cam.width, cam.height], [0, cam.height]], dtype=float
    ) - 0.5
    x = geometry.Undistort(cam.K, cam.dist, corners)
    pc = np.hstack([x * depth, np.full((4, 1), depth)])
    return cam.center_world, (pc - cam.t) @ cam.R


def Rig3d(calib, points, suggested, gravity_label="gravity"):
    """Top (x-y) and side (x-z) views of the rig: frusta, fixed points, the beads, world axes."""
    cams = [c for c in calib.cameras if c.calibrated]
    centres = np.array([c.center_world for c in cams]).reshape(-1, 3)
    extent_pts = [centres, calib.fixed_points, points]
    allp = np.vstack([p for p in extent_pts if len(p)]) if any(len(p) for p in extent_pts) else (
        np.zeros((1, 3)))
    size = float(np.max(np.ptp(allp, axis=0))) if len(allp) > 1 else 1.0
    size = max(size, 0.1)
    depth = 0.15 * size
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 5.4),
                             gridspec_kw=dict(_Margins(0.05, 0.99, 0.07, 0.95), wspace=0.15))
    for ax, (i, j), title in zip(axes, [(0, 1), (0, 2)], ["top view (x, y)", "side view (x, z)"]):
        if len(points):
            drawn = points[_Subset(len(points))]
            ax.scatter(drawn[:, i], drawn[:, j], s=1, c="#bbbbbb", label="beads (triangulated)")
        for c in cams:
            centre, far = _Frustum(c, depth)
            for k in range(4):
                ax.plot([centre[i], far[k, i]], [centre[j], far[k, j]], color="#1f77b4", lw=0.8)
            loop = np.vstack([far, far[:1]])
            ax.plot(loop[:, i], loop[:, j], color="#1f77b4", lw=0.8)
            ax.annotate(c.id, (centre[i], centre[j]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
        if len(calib.fixed_points):
            ax.scatter(calib.fixed_points[:, i], calib.fixed_points[:, j], s=40, c="black",
                       marker="^", label="fixed points", zorder=5)
        a = 0.2 * size
        for k, colour, name in [(0, "red", "X"), (1, "green", "Y"), (2, "blue", "Z")]:
            d = np.zeros(3)
            d[k] = a
            if abs(d[i]) + abs(d[j]) > 0:
                ax.annotate("", xy=(d[i], d[j]), xytext=(0, 0),
                            arrowprops=dict(arrowstyle="->", color=colour, lw=1.5))
                ax.text(d[i] * 1.1, d[j] * 1.1, name, color=colour, fontsize=8)
        if j == 2:  # Gravity along -Z, beside the Z axis.
            ax.annotate("", xy=(-0.1 * size, -a), xytext=(-0.1 * size, 0.0),
                        arrowprops=dict(arrowstyle="-|>", color="purple", lw=1.5))
            ax.text(-0.1 * size, -1.1 * a, gravity_label, color="purple", fontsize=8,
                    ha="center", va="top")
        if i == 0 and j == 1:
            for rank, s in enumerate(suggested, start=1):
                p = s.get("fixed_point_world")
                if p is None or p[0] is None or p[1] is None:
                    continue
                ax.scatter([p[0]], [p[1]], s=80, c="orange", marker="*", zorder=6,
                           edgecolors="black", linewidths=0.5,
                           label="suggested hangings" if rank == 1 else None)
                ax.annotate("#%d" % rank, (p[0], p[1]), fontsize=8, color="darkorange",
                            xytext=(4, -10), textcoords="offset points")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(title + ", metres, world frame", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, loc="best")
    return _Uri(fig)


def SpacingHistogram(errors_m):
    fig, ax = plt.subplots(figsize=(5.0, 3.0), gridspec_kw=_Margins(0.14, 0.97, 0.16, 0.9))
    ax.hist(errors_m * 1000.0, bins=40, color="#2ca02c")
    ax.set_xlabel("measured - nominal spacing of consecutive beads [mm]", fontsize=8)
    ax.set_ylabel("bead pairs", fontsize=8)
    ax.set_title("bead-spacing error (%d pairs)" % len(errors_m), fontsize=9)
    ax.tick_params(labelsize=7)
    return _Uri(fig)
