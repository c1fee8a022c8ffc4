# SPDX-License-Identifier: Apache-2.0
"""Projection with the OpenCV model (k1 k2 p1 p2 k3), triangulation and residuals of the report.

The residuals are those of the beads triangulated from the calibrated cameras: each (instant,
bead) seen by two or more cameras is triangulated (linear DLT, then Gauss-Newton on the pixel
error), and every observation is compared with the projection of its point. This needs nothing
but CALIB.json and OBS.csv, works for a fixed-point string and a free wand alike, and tests the
calibration the way a user of it would (triangulating). Because each point is fitted to the
observations it is compared with, the sum of squares of a point seen by n cameras has 2n - 3
degrees of freedom instead of 2n: the report also gives the RMS corrected for that, the number
to compare with the bundle's rms_px.
"""
import numpy as np


def Distort(K, dist, x):
    """Normalized image points (N, 2) -> pixels (N, 2)."""
    k1, k2, p1, p2, k3 = dist
    xx, yy = x[:, 0], x[:, 1]
    r2 = xx * xx + yy * yy
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = xx * radial + 2.0 * p1 * xx * yy + p2 * (r2 + 2.0 * xx * xx)
    yd = yy * radial + p1 * (r2 + 2.0 * yy * yy) + 2.0 * p2 * xx * yy
    u = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
    v = K[1, 1] * yd + K[1, 2]
    return np.stack([u, v], axis=1)


def Undistort(K, dist, uv, iterations=30):
    """Pixels (N, 2) -> normalized image points, by the fixed-point iteration OpenCV uses."""
    k1, k2, p1, p2, k3 = dist
    yd = (uv[:, 1] - K[1, 2]) / K[1, 1]
    xd = (uv[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        x = (xd - dx) / radial
        y = (yd - dy) / radial
    return np.stack([x, y], axis=1)


def Project(cam, X):
    """World points (N, 3) -> pixels (N, 2) and depths (N,)."""
    Xc = X @ cam.R.T + cam.t
    depth = Xc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = Xc[:, :2] / depth[:, None]
    return Distort(cam.K, cam.dist, x), depth


# How an observation got its residual (Triangulation.method).
NO_RESIDUAL = 0
TRIANGULATED = 1
STRING_FIT = 2


class Triangulation:
    """The beads triangulated from the calibrated cameras and each observation's residual."""

    def __init__(self):
        self.method = np.zeros(0, dtype=np.int8)  # NO_RESIDUAL, TRIANGULATED or STRING_FIT
        self.dof_share = np.zeros(0)  # expected r^2 / sigma^2 per coordinate pair, 1 - dof/2m
        self.point_key = np.zeros((0, 2), dtype=np.int64)  # (instant, bead) per point
        self.points = np.zeros((0, 3))  # world, metres
        self.obs_point = np.zeros(0, dtype=np.int64)  # point index per observation, -1: none
        self.residual = np.zeros((0, 2))  # observed - projected, pixels (NaN when no point)
        self.views = np.zeros(0, dtype=np.int64)  # cameras used by the point of an observation
        self.flagged = np.zeros(0, dtype=bool)  # left out of the point as an outlier
        self.flag_threshold_px = float("nan")


def _ProjectAll(cams, cam_index, X):
    """Pixels and depths of X[i] in camera cams[cam_index[i]]."""
    uv = np.full((len(X), 2), np.nan)
    depth = np.full(len(X), np.nan)
    for c, cam in enumerate(cams):
        sel = cam_index == c
        if np.any(sel):
            uv[sel], depth[sel] = Project(cam, X[sel])
    return uv, depth


def _Solve(cams, cam_index, norm, uv, group, num_groups, use):
    """DLT + Gauss-Newton triangulation of each group from its observations with use=True."""
    P = np.stack([np.hstack([c.R, c.t[:, None]]) for c in cams])[cam_index]
    a = norm[:, 0:1] * P[:, 2] - P[:, 0]
    b = norm[:, 1:2] * P[:, 2] - P[:, 1]
    M = np.zeros((num_groups, 4, 4))
    w = use.astype(float)[:, None, None]
    np.add.at(M, group, w * (a[:, :, None] * a[:, None, :] + b[:, :, None] * b[:, None, :]))
    _, vecs = np.linalg.eigh(M)
    h = vecs[:, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        X = h[:, :3] / h[:, 3:4]
    for _ in range(8):
        proj, _ = _ProjectAll(cams, cam_index, X[group])
        r = (uv - proj) * use[:, None]
        J = np.zeros((len(uv), 2, 3))
        step = 1e-6 * (1.0 + np.abs(X[group]))
        for k in range(3):
            Xk = X[group].copy()
            Xk[:, k] += step[:, k]
            pk, _ = _ProjectAll(cams, cam_index, Xk)
            J[:, :, k] = (pk - proj) / step[:, k : k + 1]
        J *= use[:, None, None]
        JtJ = np.zeros((num_groups, 3, 3))
        Jtr = np.zeros((num_groups, 3))
        np.add.at(JtJ, group, np.einsum("nki,nkj->nij", J, J))
        np.add.at(Jtr, group, np.einsum("nki,nk->ni", J, r))
        JtJ += 1e-9 * np.eye(3)
        ok = np.all(np.isfinite(JtJ), axis=(1, 2)) & np.all(np.isfinite(Jtr), axis=1)
        delta = np.zeros_like(X)
        delta[ok] = np.linalg.solve(JtJ[ok], Jtr[ok][:, :, None])[:, :, 0]
        X = X + delta
    return X


def Triangulate(calib, obs, flag_sigmas=5.0, max_rounds=3):
    """See _Triangulate (points of a single view are NaN on the way: no warnings for them)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _Triangulate(calib, obs, flag_sigmas, max_rounds)


def _Triangulate(calib, obs, flag_sigmas, max_rounds):
    """Triangulates every (instant, bead) seen by >= 2 calibrated cameras; see the module doc.

    Observations whose residual exceeds `flag_sigmas` robust standard deviations (median
    absolute deviation of the residual components, times sqrt(2) for |r|) are flagged as
    outliers, the worst of a point per round, and the points are triangulated again without them
    (at most `max_rounds` rounds).
    """
    result = Triangulation()
    cams = [c for c in calib.cameras if c.calibrated]
    ids = {c.id: i for i, c in enumerate(cams)}
    n = len(obs)
    result.obs_point = np.full(n, -1, dtype=np.int64)
    result.residual = np.full((n, 2), np.nan)
    result.views = np.zeros(n, dtype=np.int64)
    result.flagged = np.zeros(n, dtype=bool)
    result.method = np.zeros(n, dtype=np.int8)
    result.dof_share = np.zeros(n)
    cam_index_all = np.array([ids.get(c, -1) for c in obs.camera], dtype=np.int64)
    rows = np.nonzero(cam_index_all >= 0)[0]
    if rows.size == 0:
        return result
    keys = np.stack([obs.instant[rows], obs.bead[rows]], axis=1)
    uniq, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.reshape(-1)
    cam_index = cam_index_all[rows]
    uv = obs.uv[rows]
    norm = np.zeros_like(uv)
    for c, cam in enumerate(cams):
        sel = cam_index == c
        norm[sel] = Undistort(cam.K, cam.dist, uv[sel])
    use = np.ones(len(rows), dtype=bool)
    threshold = None
    for attempt in range(max_rounds + 1):
        X = _Solve(cams, cam_index, norm, uv, group, len(uniq), use)
        proj, depth = _ProjectAll(cams, cam_index, X[group])
        count = np.bincount(group, weights=use.astype(float), minlength=len(uniq))
        valid_point = (count >= 2) & np.all(np.isfinite(X), axis=1)
        in_front = np.ones(len(uniq), dtype=bool)
        np.logical_and.at(in_front, group, ~(use & ~(depth > 0)))
        valid_point &= in_front
        r = uv - proj
        good = valid_point[group] & np.all(np.isfinite(r), axis=1)
        if attempt == max_rounds or not np.any(good & use):
            break
        if threshold is None:  # From the first solve, where the outliers are still in.
            comps = r[good & use].reshape(-1)
            sigma = 1.4826 * np.median(np.abs(comps - np.median(comps)))
            threshold = flag_sigmas * max(sigma, 1e-6) * np.sqrt(2.0)
            result.flag_threshold_px = float(threshold)
        norm_r = np.where(good & use, np.hypot(r[:, 0], r[:, 1]), -1.0)
        # One outlier of a point pulls all its residuals: leave out only the worst per round.
        worst = np.full(len(uniq), -1.0)
        np.maximum.at(worst, group, norm_r)
        bad = (norm_r > threshold) & (norm_r == worst[group])
        if not np.any(bad):
            break
        use = use & ~bad
    count = np.bincount(group, weights=use.astype(float), minlength=len(uniq))
    result.point_key = uniq[valid_point]
    result.points = X[valid_point]
    new_index = np.cumsum(valid_point) - 1
    ok = good
    result.obs_point[rows[ok]] = new_index[group[ok]]
    result.residual[rows[ok]] = r[ok]
    result.views[rows[ok]] = count[group[ok]].astype(np.int64)
    result.flagged[rows[ok]] = ~use[ok]
    result.method[rows[ok]] = TRIANGULATED
    # A point of n views fits 3 dof to 2n residuals: each keeps (2n - 3) / 2n of its share.
    result.dof_share[rows[ok]] = 1.0 - 1.5 / np.maximum(result.views[rows[ok]], 2)
    return result


def ResidualStats(tri, sel):
    """RMS of |r| over the observations `sel` with a residual (not flagged), raw and corrected
    for the degrees of freedom that the points (or string directions) took from them."""
    s = sel & (tri.method != NO_RESIDUAL) & ~tri.flagged
    if not np.any(s):
        return {"count": 0, "rms": float("nan"), "rms_dof": float("nan")}
    r2 = np.sum(tri.residual[s] ** 2, axis=1)
    return {
        "count": int(s.sum()),
        "rms": float(np.sqrt(np.mean(r2))),
        "rms_dof": float(np.sqrt(np.sum(r2) / np.sum(tri.dof_share[s]))),
    }


def BeadSpacingErrors(tri, bead_distances):
    """Errors (metres) of the distances between consecutive triangulated beads of an instant."""
    if tri.points.shape[0] == 0 or bead_distances is None:
        return np.zeros(0)
    order = np.lexsort((tri.point_key[:, 1], tri.point_key[:, 0]))
    keys = tri.point_key[order]
    pts = tri.points[order]
    same = (keys[1:, 0] == keys[:-1, 0]) & (keys[1:, 1] == keys[:-1, 1] + 1)
    measured = np.linalg.norm(pts[1:] - pts[:-1], axis=1)[same]
    b = keys[:-1, 1][same]
    nominal = bead_distances[b + 1] - bead_distances[b]
    return measured - np.abs(nominal)


def _FibonacciSphere(n):
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _StringResiduals(cams, cam_index, uv, fixed, dist, group, directions):
    """Residuals of beads at fixed[i] + dist[i] * directions[group[i]]."""
    X = fixed + dist[:, None] * directions[group]
    proj, depth = _ProjectAll(cams, cam_index, X)
    r = uv - proj
    r[~(depth > 0)] = 1e6  # Behind a camera: never the best direction.
    return r


def FitStrings(calib, obs, rig, tri, iterations=10):
    """Residuals of the observations `tri` could not triangulate, from the string model.

    The beads of an instant lie on a line from the fixed point of its hanging, at RIG.yaml's
    distances; its direction (2 dof) is fitted per instant (the best of 400 directions, then
    Gauss-Newton on the pixel error) to those observations. This is how a single camera's beads
    get residuals; fills tri.residual, tri.views (1 + the 2 dof share, see ResidualStats) and
    returns the number of observations it fitted. Needs the fixed points of CALIB.json in
    hanging order (the solver's) and a string hung from a fixed point. Outliers are flagged and
    left out of the fit as in Triangulate.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _FitStrings(calib, obs, rig, tri, iterations)


def _RefineStrings(cams, cam_index, uv, fixed, dist, group, directions, iterations, use=None):
    """Gauss-Newton on the string directions (2 tangent parameters each) over the observations
    with use=True (all by default); the directions and their costs."""
    num = len(directions)
    w = np.ones(len(uv)) if use is None else use.astype(float)
    for _ in range(iterations):
        t1 = np.cross(directions, np.where(np.abs(directions[:, :1]) < 0.9, [[1.0, 0, 0]],
                                           [[0, 1.0, 0]]))
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        t2 = np.cross(directions, t1)
        r = _StringResiduals(cams, cam_index, uv, fixed, dist, group, directions)
        J = np.zeros((len(uv), 2, 2))
        step = 1e-6
        for k, t in enumerate((t1, t2)):
            d = directions + step * t
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            J[:, :, k] = (r - _StringResiduals(cams, cam_index, uv, fixed, dist, group, d)) / step
        r = r * w[:, None]
        J = J * w[:, None, None]
        JtJ = np.zeros((num, 2, 2))
        Jtr = np.zeros((num, 2))
        np.add.at(JtJ, group, np.einsum("nki,nkj->nij", J, J))
        np.add.at(Jtr, group, np.einsum("nki,nk->ni", J, r))
        JtJ += 1e-12 * np.eye(2)
        delta = np.linalg.solve(JtJ, Jtr[:, :, None])[:, :, 0]
        directions = directions + delta[:, :1] * t1 + delta[:, 1:] * t2
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    r = _StringResiduals(cams, cam_index, uv, fixed, dist, group, directions)
    return directions, np.bincount(group, weights=w * np.sum(r * r, axis=1), minlength=num)


def _FitStrings(calib, obs, rig, tri, iterations, flag_sigmas=5.0, max_rounds=3):
    cams = [c for c in calib.cameras if c.calibrated]
    ids = {c.id: i for i, c in enumerate(cams)}
    hangings = np.unique(obs.hanging)
    if (rig is None or rig.motion != "fixed_point" or len(hangings) != len(calib.fixed_points)
            or not cams):
        return 0
    cam_index_all = np.array([ids.get(c, -1) for c in obs.camera], dtype=np.int64)
    # Only cameras none of whose beads were triangulated (a single camera, one that shares no
    # instant): the leftovers of triangulated cameras are mostly outliers' points.
    shared = np.zeros(len(cams), dtype=bool)
    shared[np.unique(cam_index_all[(tri.method == TRIANGULATED) & (cam_index_all >= 0)])] = True
    rows = np.nonzero((cam_index_all >= 0) & (tri.method == NO_RESIDUAL))[0]
    rows = rows[~shared[cam_index_all[rows]]]
    rows = rows[obs.bead[rows] < len(rig.bead_distances)]
    if rows.size == 0:
        return 0
    instants, group = np.unique(obs.instant[rows], return_inverse=True)
    group = group.reshape(-1)
    cam_index = cam_index_all[rows]
    uv = obs.uv[rows]
    fixed = calib.fixed_points[np.searchsorted(hangings, obs.hanging[rows])]
    dist = rig.bead_distances[obs.bead[rows]]
    candidates = _FibonacciSphere(400)
    costs = np.zeros((len(candidates), len(instants)))
    for k, n in enumerate(candidates):
        r = _StringResiduals(cams, cam_index, uv, fixed, dist, group,
                             np.tile(n, (len(instants), 1)))
        costs[k] = np.bincount(group, weights=np.sum(r * r, axis=1), minlength=len(instants))
    # A bead string seen by one camera has two minima (the far end towards or away from the
    # camera): refine from the best direction and from the best one over 20 degrees away from
    # it, and keep the better result.
    first = np.argmin(costs, axis=0)
    far = candidates @ candidates[first].T < np.cos(np.radians(20.0))
    second = np.argmin(np.where(far, costs, np.inf), axis=0)
    best_cost = np.full(len(instants), np.inf)
    directions = np.zeros((len(instants), 3))
    for start in (first, second):
        d, cost = _RefineStrings(cams, cam_index, uv, fixed, dist, group, candidates[start],
                                 iterations)
        better = cost < best_cost
        best_cost[better] = cost[better]
        directions[better] = d[better]
    # The outliers as in Triangulate: the worst of an instant per round, if over 5 robust sd
    # (from the first fit), left out of the next fit.
    use = np.ones(len(rows), dtype=bool)
    threshold = None
    for _ in range(max_rounds + 1):
        r = _StringResiduals(cams, cam_index, uv, fixed, dist, group, directions)
        ok = np.all(np.abs(r) < 1e5, axis=1)
        norm = np.where(ok & use, np.hypot(r[:, 0], r[:, 1]), -1.0)
        if threshold is None and np.any(ok):
            comps = r[ok].reshape(-1)
            sigma = 1.4826 * np.median(np.abs(comps - np.median(comps)))
            threshold = flag_sigmas * max(sigma, 1e-6) * np.sqrt(2.0)
        worst = np.full(len(instants), -1.0)
        np.maximum.at(worst, group, norm)
        bad = (norm > threshold) & (norm == worst[group]) if threshold is not None else ~ok
        if not np.any(bad):
            break
        use &= ~bad
        directions, _ = _RefineStrings(cams, cam_index, uv, fixed, dist, group, directions,
                                       iterations, use)
    m_used = np.bincount(group, weights=use.astype(float), minlength=len(instants))
    ok &= m_used[group] >= 2
    tri.residual[rows[ok]] = r[ok]
    tri.flagged[rows[ok]] = ~use[ok]
    tri.method[rows[ok]] = STRING_FIT
    tri.dof_share[rows[ok]] = 1.0 - 1.0 / m_used[group[ok]]  # 2 dof per instant of m beads.
    return int(ok.sum())
