# SPDX-License-Identifier: Apache-2.0
"""The report's sections: verdict, cameras, rig, bundle, warnings, bead spacing, next hangings."""
import math

import numpy as np

from . import figures, geometry
from .page import Derived, Document, Esc, Img, Num, Table

# Keys under which a solver might record its bundle convergence (none does in version 1).
CONVERGENCE_KEYS = ("bundle", "convergence", "bundle_convergence", "solver_summary")


def _Fmt(x, fmt="%.4g"):
    return "n/a" if x is None or not math.isfinite(x) else fmt % x


def Verdict(calib, num_warnings):
    raw = calib.raw
    success = bool(raw.get("success", True))
    cls = "fail" if not success else ("warn" if num_warnings else "ok")
    word = "calibrated" if success else "FAILED"
    return (
        '<div class="verdict %s" id="verdict"><b>%s</b>: rms %s px, %s warning(s), '
        "%d of %d cameras calibrated, bead-spacing error %s mm<br>%s</div>"
        % (
            cls, word, Num(raw.get("rms_px"), "rms_px", "%.3f"),
            '<span id="num-warnings" data-value="%d">%d</span>' % (num_warnings, num_warnings),
            sum(c.calibrated for c in calib.cameras), len(calib.cameras),
            Num(raw.get("bead_spacing_error_mm"), "bead_spacing_error_mm", "%.3f"),
            Esc(raw.get("message", "")),
        )
    )


def Summary(calib, obs, tri, inputs_used):
    raw = calib.raw
    overall = geometry.ResidualStats(tri, np.ones(len(obs), dtype=bool))
    rows = [
        ("calibration_id", Esc(raw.get("calibration_id", "not recorded"))),
        ("world frame", Esc(raw.get("world_frame", "not recorded"))),
        ("instants", Num(raw.get("num_instants"), "num_instants", "%d")),
        ("observations used", Num(raw.get("num_observations"), "num_observations", "%d")),
        ("outliers removed by the solver", Num(raw.get("num_outliers"), "num_outliers", "%d")),
        ("rms (bundle)", Num(raw.get("rms_px"), "rms_px", "%.4f") + " px"),
        ("bead-spacing error", Num(raw.get("bead_spacing_error_mm"), "bead_spacing_error_mm",
                                   "%.4f") + " mm rms, " +
         Num(raw.get("bead_spacing_error_pct"), "bead_spacing_error_pct", "%.4f") + " %"),
        ("rows of OBS.csv", "%d" % len(obs)),
        ("beads triangulated by the report", "%d" % len(tri.points)),
        ("observations with a residual", "%d triangulated, %d from the string model, %d none" % (
            np.sum(tri.method == geometry.TRIANGULATED), np.sum(tri.method == geometry.STRING_FIT),
            np.sum(tri.method == geometry.NO_RESIDUAL))),
        ("rms of the report's residuals", Derived(overall["rms"], "rms_triangulated") +
         " px, corrected for the degrees of freedom fitted " +
         Derived(overall["rms_dof"], "rms_triangulated_dof") + " px"),
        ("inputs", Esc(inputs_used)),
    ]
    note = raw.get("bead_spacing_error_note")
    if note:
        rows.append(("bead-spacing note", Esc(note)))
    body = Table(None, [((k, "text"), (v, "text")) for k, v in rows])
    return "<h2>Summary</h2>" + body + (
        '<p class="note">Residuals of this report: each (instant, bead) seen by two or more '
        "calibrated cameras is triangulated with CALIB.json's K, dist and poses (linear "
        "triangulation refined by Gauss-Newton on the pixel error) and projected back; "
        "observations farther than %s px (5 robust sd) are flagged as outliers and left out of "
        "their point. Each point is fitted to the beads it is compared with, so the raw rms is "
        "smaller than the bundle's by about sqrt((2n - 3) / 2n) for n cameras; the corrected "
        "value is the one to compare with rms_px. Beads that no two calibrated cameras saw "
        "at one instant (a single camera) get their residuals from the string model instead, "
        "with --rig: the beads of an instant on a line from the fixed point of its hanging at "
        "RIG.yaml's distances, its direction fitted (2 dof per instant). The report's rms "
        "is per bead, sqrt(mean |r|^2), the meaning of every rms_px that plumb writes.</p>"
        % _Fmt(tri.flag_threshold_px, "%.2f")
    )


def _IntrinsicsTable(cam, index):
    raw = cam.raw
    key = "cameras[%d]" % index
    ks = raw.get("K_stddev", {}) or {}
    ds = raw.get("dist_stddev", {}) or {}
    K = raw["K"]
    values = {"fx": K[0][0], "fy": K[1][1], "cx": K[0][2], "cy": K[1][2], "skew": K[0][1]}
    where = {"fx": "[0][0]", "fy": "[1][1]", "cx": "[0][2]", "cy": "[1][2]", "skew": "[0][1]"}
    rows = []
    for name in ("fx", "fy", "cx", "cy", "skew"):
        rows.append((name, Num(values[name], key + ".K" + where[name], "%.3f"),
                     Num(ks.get(name), key + ".K_stddev." + name, "%.3f"), "px"))
    for i, name in enumerate(("k1", "k2", "p1", "p2", "k3")):
        rows.append((name, Num(raw["dist"][i], "%s.dist[%d]" % (key, i), "%.6g"),
                     Num(ds.get(name), key + ".dist_stddev." + name, "%.3g"), ""))
    return Table(["parameter", "value", "standard deviation", "unit"], rows)


def CameraSection(cam, index, obs, tri):
    raw = cam.raw
    key = "cameras[%d]" % index
    sel = obs.camera == cam.id
    uv = obs.uv[sel]
    stats = geometry.ResidualStats(tri, sel)
    c = cam.center_world
    facts = Table(
        ["calibrated", "rms (bundle)", "rms (report, dof-corrected)", "beads in OBS.csv",
         "observations used", "outliers removed", "flagged by the report", "instants",
         "coverage (8x6 grid)", "centre in the world [m]", "distortion model"],
        [(
            "yes" if cam.calibrated else "no",
            Num(raw.get("rms_px"), key + ".rms_px", "%.4f"),
            Derived(stats["rms_dof"], "rms_dof:" + cam.id),
            "%d" % int(sel.sum()),
            Num(raw.get("num_observations"), key + ".num_observations", "%d"),
            Num(raw.get("num_outliers"), key + ".num_outliers", "%d"),
            "%d" % int(np.sum(tri.flagged[sel])),
            Num(raw.get("num_instants"), key + ".num_instants", "%d"),
            Num(raw.get("coverage"), key + ".coverage", "%.3f"),
            "%.3f, %.3f, %.3f" % (c[0], c[1], c[2]) if cam.calibrated else "n/a",
            Esc(raw.get("distortion_model", "not recorded")),
        )],
    )
    imgs = []
    if len(uv):
        imgs.append(Img(figures.CoverageMap(cam, uv), "coverage of " + cam.id, "coverage-map",
                        "coverage-%d" % index).replace("<img ", '<img data-camera="%s" ' %
                                                       Esc(cam.id), 1))
    else:
        imgs.append('<p class="note coverage-map-missing">no beads of this camera in OBS.csv</p>')
    if cam.calibrated and np.any(tri.method[sel] != geometry.NO_RESIDUAL):
        imgs.append(Img(figures.Residuals(cam, uv, tri.residual[sel], tri.flagged[sel]),
                        "residuals of " + cam.id, "residuals", "residuals-%d" % index))
    elif cam.calibrated:
        imgs.append('<p class="note">No residuals: none of its beads was seen by another '
                    "calibrated camera at the same instant (triangulation needs two), and the "
                    "string model needs --rig and the fixed points.</p>")
    if cam.calibrated:
        imgs.append(Img(figures.DistortionCurve(cam), "distortion of " + cam.id, "distortion",
                        "distortion-%d" % index))
    warns = raw.get("warnings", []) or []
    warn_html = ("<ul>" + "".join('<li class="warning">%s</li>' % Esc(w) for w in warns) + "</ul>"
                 if warns else "<p>no warnings</p>")
    timing = []  # The keys DESIGN.md reserves for the timing issues, when CALIB.json has them.
    if "time_offset_ns" in raw:
        timing.append("time offset %s ns (sd %s ns)" % (
            Num(raw.get("time_offset_ns"), key + ".time_offset_ns", "%.0f"),
            Num(raw.get("time_offset_stddev_ns"), key + ".time_offset_stddev_ns", "%.0f")
            if "time_offset_stddev_ns" in raw else "not recorded"))
    if "line_delay_ns" in raw:
        timing.append("line delay %s ns" % Num(raw.get("line_delay_ns"), key + ".line_delay_ns",
                                               "%.1f"))
    if timing:
        facts += '<p class="timing">%s</p>' % "; ".join(timing)
    selection = raw.get("distortion_selection")
    return (
        '<div class="camera" id="camera-%d" data-camera="%s"><h3>camera %s</h3>%s%s'
        '<div class="figures">%s</div>%s%s</div>'
        % (index, Esc(cam.id), Esc(cam.id), facts, _IntrinsicsTable(cam, index), "".join(imgs),
           ('<p class="note">distortion selection: %s</p>' % Esc(selection)) if selection else "",
           warn_html)
    )


def RigSection(calib, tri):
    gravity = "gravity" in str(calib.raw.get("world_frame", ""))
    text = ("World axes X red, Y green, Z blue at the origin; the purple arrow is gravity (-Z, "
            "as the world_frame of CALIB.json says)." if gravity else
            "World axes X red, Y green, Z blue at the origin; CALIB.json's world_frame does not "
            "say where gravity points, the purple arrow is -Z.")
    uri = figures.Rig3d(calib, tri.points, calib.suggested, "gravity" if gravity else "-Z")
    return ('<h2>The rig</h2><img class="rig" id="rig-3d" alt="rig, top and side views" src="%s">'
            '<p class="note">Camera frusta (blue), fixed points (black triangles), the beads the '
            "report triangulated (grey: the swept cap of the string), suggested hangings "
            "(orange stars, numbered as in the table). %s</p>" % (uri, text))


def BundleSection(calib):
    raw = calib.raw
    found = [k for k in CONVERGENCE_KEYS if k in raw]
    if found:
        rows = []
        for k in found:
            v = raw[k]
            items = v.items() if isinstance(v, dict) else [(k, v)]
            for name, value in items:
                rows.append(((Esc(name), "text"), (Esc(value), "text")))
        conv = Table(["key", "value"], rows)
    else:
        conv = ('<p id="convergence-not-recorded">Bundle convergence (iterations, cost per '
                "iteration) is not recorded in CALIB.json; `plumb --log-level debug solve` "
                "prints Ceres' summaries of the solves.</p>")
    per_camera = ", ".join("%s %s" % (Esc(c.id), Num(c.raw.get("num_outliers"),
                                                     "cameras[%d].num_outliers" % i, "%d"))
                           for i, c in enumerate(calib.cameras))
    return ("<h2>Bundle adjustment</h2>%s<p>Outliers removed by the solver: %s in total (%s). "
            "Which observations were removed is not recorded in CALIB.json; the residual plots "
            "mark those the report's own triangulation flags.</p>"
            % (conv, Num(raw.get("num_outliers"), "num_outliers", "%d"), per_camera))


def WarningsSection(calib):
    warns = calib.raw.get("warnings", []) or []
    if not warns:
        return '<h2>Warnings</h2><p id="warnings">none</p>'
    return ('<h2>Warnings</h2><ul id="warnings">' +
            "".join('<li class="warning">%s</li>' % Esc(w) for w in warns) + "</ul>")


def SpacingSection(calib, tri, rig):
    raw = calib.raw
    head = ("<h2>Bead spacing</h2><p>CALIB.json: %s mm rms (%s %%).</p>"
            % (Num(raw.get("bead_spacing_error_mm"), "bead_spacing_error_mm", "%.4f"),
               Num(raw.get("bead_spacing_error_pct"), "bead_spacing_error_pct", "%.4f")))
    if rig is None:
        return head + ('<p id="spacing-not-available">The histogram needs the bead distances: '
                       "give --rig RIG.yaml.</p>")
    errors = geometry.BeadSpacingErrors(tri, rig.bead_distances)
    if errors.size == 0:
        return head + ('<p id="spacing-not-available">No two consecutive beads of an instant were '
                       "triangulated (a bead needs two calibrated cameras).</p>")
    rms = float(np.sqrt(np.mean(errors ** 2))) * 1000.0
    return head + (
        '<img class="spacing" id="spacing-histogram" alt="bead-spacing errors" src="%s">'
        "<p>Distances between consecutive beads of the report's triangulated instants minus "
        "RIG.yaml's: %s pairs, rms %s mm.</p>"
        % (figures.SpacingHistogram(errors), Derived(errors.size, "spacing_pairs", "%d"),
           Derived(rms, "spacing_rms_mm", "%.4f")))


def SuggestedSection(calib):
    hangings = calib.suggested
    if not hangings:
        return '<h2>Where to hang next</h2><p id="suggested">CALIB.json suggests no hanging.</p>'
    rows = []
    for r, s in enumerate(hangings):
        k = "suggested_hangings[%d]" % r
        p = s.get("fixed_point_world", [None] * 3)

        def mm(name, s=s, k=k):
            v = s.get(name)
            return Num(v * 1000.0 if isinstance(v, (int, float)) else None, k + "." + name + "*1000",
                       "%.2f")

        rows.append((
            "#%d" % (r + 1),
            ", ".join(Num(p[i], "%s.fixed_point_world[%d]" % (k, i), "%.3f") for i in range(3)),
            mm("predicted_mean_center_stddev_m"), mm("current_mean_center_stddev_m"),
            mm("predicted_max_center_stddev_m"), mm("current_max_center_stddev_m"),
            (Esc(", ".join(s.get("cameras_gaining", []) or [])), "text"),
        ))
    return ('<h2>Where to hang next</h2><div id="suggested">' + Table(
        ["rank", "fixed point (world) [m]", "predicted mean centre sd [mm]", "now [mm]",
         "predicted worst centre sd [mm]", "now [mm]", "cameras gaining most"], rows) +
        '</div><p class="note">Best first; marked on the top view of the rig.</p>')


def Build(calib, obs, rig, inputs_used):
    tri = geometry.Triangulate(calib, obs)
    geometry.FitStrings(calib, obs, rig, tri)
    warns = calib.raw.get("warnings", []) or []
    body = [
        "<h1>plumb calibration report</h1>",
        Verdict(calib, len(warns)),
        Summary(calib, obs, tri, inputs_used),
        WarningsSection(calib),
        "<h2>Cameras</h2>",
        "".join(CameraSection(c, i, obs, tri) for i, c in enumerate(calib.cameras)),
        RigSection(calib, tri),
        BundleSection(calib),
        SpacingSection(calib, tri, rig),
        SuggestedSection(calib),
    ]
    return Document("plumb report: " + str(calib.raw.get("calibration_id", "")), "\n".join(body))
