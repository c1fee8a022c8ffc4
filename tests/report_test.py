# SPDX-License-Identifier: Apache-2.0
"""End-to-end test of `plumb report`: simulate -> solve -> report on a small room, then checks.

The page must be well-formed HTML without external assets, hold one coverage map per camera and
CALIB.json's numbers exactly, flag the simulated outliers, open in headless Chromium (a
non-blank screenshot), and the bad inputs must be refused with the reason. Exit 77 (skipped)
only when Chromium is absent, after every other check has passed.

usage: report_test.py --plumb PATH/plumb --workdir DIR [--chromium chromium] [--keep]
"""
import argparse
import base64
import html.parser
import json
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np

ROOM = """\
seed: 21
cameras: {count: 4, image_size: [1024, 768], focal_length_px: 1000}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
hangings: [{fixed_point_m: [0, 0, 2.5], duration_s: 30}]
observations: {noise_sigma_px: 0.3, outlier_fraction: 0.01, outlier_range_px: [20, 200]}
"""
# One camera: its beads get residuals from the string model (no second camera to triangulate).
ROOM_SINGLE = ROOM.replace("seed: 21", "seed: 5").replace(
    "count: 4, image_size: [1024, 768], focal_length_px: 1000",
    "count: 1, image_size: [800, 600], focal_length_px: 800")
NOISE_SIGMA_PX = 0.3
OUTLIER_MIN_PX = 20.0
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}

failures = []


def Check(condition, message):
    if not condition:
        failures.append(message)
        print("FAIL: " + message, file=sys.stderr)
    return condition


class Page(html.parser.HTMLParser):
    """Well-formedness (every element closed in order) and the elements the checks need."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack = []
        self.errors = []
        self.doctype = False
        self.elements = []  # (tag, attrs dict, text)
        self._open_text = []

    def handle_decl(self, decl):
        self.doctype = self.doctype or decl.lower() == "doctype html"

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.elements.append([tag, a, ""])
        if tag not in VOID:
            self.stack.append((tag, len(self.elements) - 1))

    def handle_startendtag(self, tag, attrs):
        self.elements.append([tag, dict(attrs), ""])

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1][0] != tag:
            self.errors.append("</%s> at line %d closes %s" % (
                tag, self.getpos()[0], self.stack[-1][0] if self.stack else "nothing"))
            return
        self.stack.pop()

    def handle_data(self, data):
        for _, index in self.stack[-1:]:
            self.elements[index][2] += data


def Run(cmd, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def Lookup(calib, key):
    """Value of a data-key path such as cameras[0].K[0][2] or suggested_hangings[0].x*1000."""
    scale = 1.0
    if key.endswith("*1000"):
        key, scale = key[:-5], 1000.0
    v = calib
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", key):
        v = v[int(part[1:-1])] if part.startswith("[") else v[part]
    return None if v is None else v * scale


def TextMatches(text, value):
    """The shown text is `value` rounded to the digits shown."""
    m = re.fullmatch(r"(-?\d+)(?:\.(\d+))?(?:e([-+]\d+))?", text.strip())
    if not m:
        return False
    decimals = len(m.group(2) or "")
    exponent = int(m.group(3) or 0)
    half_ulp = 0.5 * 10.0 ** (exponent - decimals)
    return abs(float(text) - value) <= half_ulp * (1 + 1e-9) + 1e-12 * abs(value)


def CheckPage(path, calib, obs_cameras, spacing):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    page = Page()
    page.feed(text)
    page.close()
    Check(page.doctype, "%s: no <!DOCTYPE html>" % path)
    Check(not page.errors, "%s: not well-formed: %s" % (path, page.errors[:3]))
    Check(not page.stack, "%s: unclosed elements %s" % (path, [t for t, _ in page.stack]))
    for tag, a, _ in page.elements:
        for attr in ("src", "href"):
            v = a.get(attr)
            if v is None:
                continue
            Check(not re.match(r"\s*(https?:)?//", v), "%s: <%s %s=%s> is external"
                  % (path, tag, attr, v[:60]))
            if tag == "img":
                ok = v.startswith("data:image/png;base64,")
                Check(ok, "%s: <img> src is not an embedded PNG: %s" % (path, v[:40]))
                if ok:
                    Check(base64.b64decode(v[22:])[:8] == b"\x89PNG\r\n\x1a\n",
                          "%s: <img id=%s> is not a PNG" % (path, a.get("id")))
    Check(not re.search(r"<(script|link|iframe)\b", text), "%s: has script/link/iframe" % path)

    maps = [a for tag, a, _ in page.elements
            if tag == "img" and "coverage-map" in a.get("class", "").split()]
    Check(sorted(a.get("data-camera") for a in maps) == sorted(obs_cameras),
          "%s: coverage maps of %s, expected one per camera %s"
          % (path, [a.get("data-camera") for a in maps], sorted(obs_cameras)))
    Check(len({a.get("id") for a in maps}) == len(maps), "%s: coverage map ids repeat" % path)

    # Every number taken from CALIB.json equals it exactly (data-value) and as shown (text).
    shown = {}
    for tag, a, body in page.elements:
        if tag == "span" and "num" in a.get("class", "").split():
            key, value = a["data-key"], a["data-value"]
            try:
                expected = Lookup(calib, key)
            except (KeyError, IndexError, TypeError):
                Check(False, "%s: data-key %s is not in CALIB.json" % (path, key))
                continue
            shown[key] = body
            if expected is None:
                Check(value == "null", "%s: %s shows %s, CALIB.json has null" % (path, key, value))
                continue
            Check(value != "null" and float(value) == float(expected),
                  "%s: %s data-value %s != CALIB.json %r" % (path, key, value, expected))
            Check(TextMatches(body, float(expected)),
                  "%s: %s shows '%s' for %r" % (path, key, body, expected))
    required = ["rms_px", "bead_spacing_error_mm", "num_outliers"]
    for i, cam in enumerate(calib["cameras"]):
        required += ["cameras[%d].%s" % (i, k) for k in (
            "rms_px", "num_outliers", "K[0][0]", "K[1][1]", "K[0][2]", "K[1][2]",
            "K_stddev.fx", "K_stddev.fy", "K_stddev.cx", "K_stddev.cy", "dist[0]", "dist[1]",
            "dist_stddev.k1")]
    for i, _ in enumerate(calib["suggested_hangings"]):
        required += ["suggested_hangings[%d].fixed_point_world[%d]" % (i, k) for k in range(3)]
    missing = [k for k in required if k not in shown]
    Check(not missing, "%s: CALIB.json numbers not on the page: %s" % (path, missing))
    Check(any(a.get("id") == "verdict" for _, a, _ in page.elements), "%s: no verdict" % path)
    warn = [a for _, a, _ in page.elements if a.get("id") == "num-warnings"]
    Check(len(warn) == 1 and int(warn[0]["data-value"]) == len(calib["warnings"]),
          "%s: warnings count %s, CALIB.json has %d" % (path, warn, len(calib["warnings"])))
    ids = {a.get("id") for _, a, _ in page.elements}
    Check(("spacing-histogram" in ids) == spacing and ("spacing-not-available" in ids) != spacing,
          "%s: bead-spacing histogram presence wrong (expected: %s)" % (path, spacing))
    Check("rig-3d" in ids, "%s: no rig view" % path)
    Check("suggested" in ids, "%s: no suggested hangings section" % path)
    derived = {a.get("data-name"): a.get("data-value") for tag, a, _ in page.elements
               if tag == "span" and "derived" in a.get("class", "").split()}
    return derived


def TrueOutliers(noisy, exact):
    """The beads of OBS_noisy.csv that the simulation moved far from their exact position."""
    where = {(c, i, b): uv for c, i, b, uv in zip(exact.camera, exact.instant, exact.bead, exact.uv)}
    moved = np.array([np.hypot(*(uv - where[(c, i, b)]))
                      for c, i, b, uv in zip(noisy.camera, noisy.instant, noisy.bead, noisy.uv)])
    return moved > OUTLIER_MIN_PX / 2


def CheckGeometry(report_dir, calib_path, noisy_path, exact_path, rig_path):
    """The report's triangulation flags exactly the simulated outliers it can see, and its
    dof-corrected rms agrees with the bundle's within the sampling error."""
    sys.path.insert(0, report_dir)
    from plumb_report import geometry, inputs  # noqa: E402

    calib = inputs.ReadCalibration(calib_path)
    noisy = inputs.ReadObservations(noisy_path)
    exact = inputs.ReadObservations(exact_path)
    inputs.CheckConsistent(calib, noisy, inputs.ReadRig(rig_path))
    outlier = TrueOutliers(noisy, exact)
    tri = geometry.Triangulate(calib, noisy)
    seen = tri.obs_point >= 0
    Check(outlier.sum() > 5, "the room should have outliers (%d)" % outlier.sum())
    Check(np.array_equal(tri.flagged[seen], outlier[seen]),
          "flagged %d observations, %d of them outliers; %d outliers with a point"
          % (tri.flagged.sum(), (tri.flagged & outlier).sum(), (outlier & seen).sum()))
    # Flag threshold: 5 robust sd of |r|; noise 0.3 px per coordinate gives ~5 * 0.3 * sqrt(2).
    Check(abs(tri.flag_threshold_px - 5 * NOISE_SIGMA_PX * math.sqrt(2)) < 0.3 *
          5 * NOISE_SIGMA_PX * math.sqrt(2), "flag threshold %.3f px" % tri.flag_threshold_px)
    stats = geometry.ResidualStats(tri, np.ones(len(noisy), dtype=bool))
    n = stats["count"]
    # The bundle's rms_px is sqrt(sum r^2 / N) over its inliers, which fits p parameters (the
    # string's 2 dof per instant, about 15 per camera): it expects sqrt(1 - p / 2N) of the noise,
    # the dof-corrected rms the noise itself. Both are rms of 2N components: relative sd 1/sqrt(4N).
    p = 2 * calib.raw["num_instants"] + 15 * len(calib.cameras)
    expected_ratio = 1.0 + p / (4.0 * n)
    tolerance = 5 / math.sqrt(4 * n)
    ratio = stats["rms_dof"] / calib.raw["rms_px"]
    Check(abs(ratio - expected_ratio) < tolerance,
          "dof-corrected rms %.4f vs the bundle's %.4f (ratio %.4f, expected %.4f +- %.4f)"
          % (stats["rms_dof"], calib.raw["rms_px"], ratio, expected_ratio, tolerance))
    print("triangulation: %d outliers, %d flagged, rms %.4f (dof-corrected %.4f) vs bundle %.4f:"
          " ratio %.4f, expected %.4f +- %.4f" % (outlier.sum(), tri.flagged.sum(), stats["rms"],
                                                  stats["rms_dof"], calib.raw["rms_px"], ratio,
                                                  expected_ratio, tolerance))
    return stats


def CheckRefusals(plumb, work, calib, obs, rig):
    with open(calib, encoding="utf-8") as f:
        good = json.load(f)
    out = os.path.join(work, "refused.html")

    def Refused(name, mutate_calib=None, obs_text=None, expect=(), code=1, extra=()):
        c = calib
        o = obs
        if mutate_calib is not None:
            j = json.loads(json.dumps(good))
            mutate_calib(j)
            c = os.path.join(work, name + ".json")
            with open(c, "w", encoding="utf-8") as f:
                json.dump(j, f)
        if obs_text is not None:
            o = os.path.join(work, name + ".csv")
            with open(o, "w", encoding="utf-8") as f:
                f.write(obs_text)
        if os.path.exists(out):
            os.remove(out)
        r = Run([plumb, "report", c, "--observations", o, "--out", out, *extra])
        Check(r.returncode == code, "%s: exit %d, expected %d (%s)" % (name, r.returncode, code,
                                                                      r.stderr.strip()))
        for e in expect:
            Check(e in r.stderr, "%s: message lacks '%s': %s" % (name, e, r.stderr.strip()))
        Check(not os.path.exists(out), "%s: wrote %s anyway" % (name, out))
        print("%s: exit %d: %s" % (name, r.returncode, r.stderr.strip()[:300]))

    def Rename(j):
        j["cameras"][1]["id"] = "camX"

    def Shrink(j):
        j["cameras"][2]["image_size"] = [320, 240]

    Refused("renamed_camera", Rename, expect=("cameras differ", "cam1", "camX"))
    Refused("image_size", Shrink, expect=("image sizes differ", "cam2", "320x240"))
    with open(rig, encoding="utf-8") as f:
        rig_text = f.read()
    for name, old, new, expect in [
            ("rig_image_size", '"cam2"\n    image_size: [1024, 768]',
             '"cam2"\n    image_size: [2048, 1536]', ("image sizes differ", "cam2", "2048x1536")),
            ("rig_camera", 'id: "cam3"', 'id: "camY"', ("cameras differ", "cam3", "camY"))]:
        Check(old in rig_text, "RIG.yaml of plumb simulate changed: no %r" % old)
        changed = os.path.join(work, name + ".yaml")
        with open(changed, "w", encoding="utf-8") as f:
            f.write(rig_text.replace(old, new))
        Refused(name, expect=expect, extra=("--rig", changed))
    with open(calib, encoding="utf-8") as f:
        truncated = f.read()[: 200]
    bad = os.path.join(work, "truncated.json")
    with open(bad, "w", encoding="utf-8") as f:
        f.write(truncated)
    r = Run([plumb, "report", bad, "--observations", obs, "--out", out])
    Check(r.returncode == 1 and "truncated.json" in r.stderr and "JSON" in r.stderr,
          "truncated CALIB.json: exit %d: %s" % (r.returncode, r.stderr.strip()))
    print("truncated_json: exit %d: %s" % (r.returncode, r.stderr.strip()[:200]))
    with open(obs, encoding="utf-8") as f:
        lines = f.read().splitlines()
    fields = lines[3].split(",")
    fields[3] = "twelve"
    Refused("bad_csv_number", obs_text="\n".join(lines[:3] + [",".join(fields)] + lines[4:]),
            expect=(":4:", "u 'twelve' is not a number"))
    Refused("bad_csv_header", obs_text="cam,instant,bead,u,v\n", expect=("'camera'",))
    r = Run([plumb, "report", calib, "--out", out])
    Check(r.returncode == 2 and "--observations" in r.stderr,
          "missing --observations: exit %d: %s" % (r.returncode, r.stderr.strip()))


def CheckScreenshot(chromium, page, png, work):
    r = Run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--user-data-dir=" + os.path.join(work, "chromium-profile"),
             "--screenshot=" + png, "--window-size=1280,3000", "file://" + page], timeout=120)
    if not Check(r.returncode == 0 and os.path.exists(png),
                 "chromium exit %d: %s" % (r.returncode, r.stderr[-500:])):
        return
    import matplotlib.image

    img = matplotlib.image.imread(png)[:, :, :3]
    non_white = np.mean(np.any(img < 0.9, axis=2))
    colourful = np.mean(np.ptp(img, axis=2) > 0.2)  # the plots' colours, not only black text
    Check(img.shape[0] == 3000 and img.shape[1] == 1280, "screenshot is %s" % (img.shape,))
    Check(non_white > 0.05 and colourful > 0.005,
          "screenshot looks blank: %.3f non-white, %.4f coloured" % (non_white, colourful))
    print("screenshot %s: %.1f %% non-white, %.2f %% coloured" % (png, 100 * non_white,
                                                                 100 * colourful))


def SimulateAndSolve(plumb, work, name, room):
    """plumb simulate (150 instants of `room`) and plumb solve: (sim, CALIB path, CALIB, ids)."""
    with open(os.path.join(work, name + ".yaml"), "w") as f:
        f.write(room)
    sim = os.path.join(work, name)
    r = Run([plumb, "simulate", "--room", os.path.join(work, name + ".yaml"), "--no-images",
             "--quiet", "--frames", "150", "--out", sim])
    if not Check(r.returncode == 0, "simulate %s: %s" % (name, r.stderr)):
        return None
    calib = os.path.join(work, name + "_calib.json")
    obs = os.path.join(sim, "OBS_noisy.csv")
    r = Run([plumb, "solve", "--observations", obs, "--rig", os.path.join(sim, "RIG.yaml"),
             "--out", calib])
    if not Check(r.returncode == 0, "solve %s: %s" % (name, r.stderr[-1000:])):
        return None
    with open(calib, encoding="utf-8") as f:
        calib_json = json.load(f)
    cameras = sorted({line.split(",")[0] for line in open(obs).read().splitlines()[1:]})
    return sim, calib, calib_json, cameras


def CheckSingleCamera(plumb, work):
    """One camera: the page holds its numbers, and the string model's dof-corrected rms of |r|
    estimates the simulated noise, sqrt(2) sigma per bead, within 5 sd of an rms of 2N values."""
    solved = SimulateAndSolve(plumb, work, "single", ROOM_SINGLE)
    if solved is None:
        return
    sim, calib, calib_json, cameras = solved
    page = os.path.join(work, "single.html")
    r = Run([plumb, "report", calib, "--observations", os.path.join(sim, "OBS_noisy.csv"),
             "--rig", os.path.join(sim, "RIG.yaml"), "--out", page])
    if not Check(r.returncode == 0, "single-camera report: exit %d: %s" % (r.returncode,
                                                                         r.stderr)):
        return
    derived = CheckPage(page, calib_json, cameras, spacing=False)
    rms = float(derived.get("rms_dof:" + cameras[0], "nan"))
    n = calib_json["cameras"][0]["num_observations"]
    expected = NOISE_SIGMA_PX * math.sqrt(2)
    Check(abs(rms / expected - 1) < 5 / math.sqrt(4 * n),
          "single camera: string-model rms %.4f px, the noise gives %.4f (N %d)"
          % (rms, expected, n))
    from plumb_report import geometry, inputs  # noqa: E402 (on sys.path from CheckGeometry)

    c = inputs.ReadCalibration(calib)
    noisy = inputs.ReadObservations(os.path.join(sim, "OBS_noisy.csv"))
    outlier = TrueOutliers(noisy, inputs.ReadObservations(os.path.join(sim, "OBS.csv")))
    tri = geometry.Triangulate(c, noisy)
    fitted = geometry.FitStrings(c, noisy, inputs.ReadRig(os.path.join(sim, "RIG.yaml")), tri)
    Check(fitted == len(noisy) and np.array_equal(tri.flagged, outlier),
          "single camera: %d of %d beads fitted, %d flagged, %d outliers, %d both"
          % (fitted, len(noisy), tri.flagged.sum(), outlier.sum(), (tri.flagged & outlier).sum()))
    print("single camera: string-model rms (dof-corrected) %.4f px, noise %.4f px; %d outliers,"
          " %d flagged" % (rms, expected, outlier.sum(), tri.flagged.sum()))


def Main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--plumb", required=True)
    parser.add_argument("--workdir", required=True)
    parser.add_argument("--chromium", default="chromium")
    parser.add_argument("--keep", action="store_true")
    args = parser.parse_args()
    work = os.path.abspath(os.path.join(args.workdir, "report_test"))
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    report_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "report")
    solved = SimulateAndSolve(args.plumb, work, "room", ROOM)
    if solved is None:
        return 1
    sim, calib, calib_json, cameras = solved
    obs = os.path.join(sim, "OBS_noisy.csv")
    rig = os.path.join(sim, "RIG.yaml")
    Check(len(calib_json["suggested_hangings"]) > 0, "the 4-camera room should suggest hangings")

    page = os.path.join(work, "report.html")
    r = Run([args.plumb, "report", calib, "--observations", obs, "--rig", rig, "--out", page])
    if Check(r.returncode == 0, "report: exit %d: %s" % (r.returncode, r.stderr)):
        derived = CheckPage(page, calib_json, cameras, spacing=True)
        stats = CheckGeometry(report_dir, calib, obs, os.path.join(sim, "OBS.csv"), rig)
        Check(derived.get("rms_triangulated_dof") == repr(stats["rms_dof"]),
              "page rms_triangulated_dof %s, geometry %r" % (derived.get("rms_triangulated_dof"),
                                                             stats["rms_dof"]))
        spacing = float(derived.get("spacing_rms_mm", "nan"))
        pairs = int(derived.get("spacing_pairs", "0"))
        # The same beads and calibration as the solver's bead-spacing rms: they may differ by
        # the outliers each leaves out, well within the sampling sd of an rms, 1/sqrt(2 pairs).
        Check(pairs > 0 and abs(spacing / calib_json["bead_spacing_error_mm"] - 1) <
              5 / math.sqrt(2 * max(pairs, 1)),
              "spacing rms %.4f mm of %d pairs vs CALIB.json %.4f"
              % (spacing, pairs, calib_json["bead_spacing_error_mm"]))
    page_norig = os.path.join(work, "report_norig.html")
    r = Run([args.plumb, "report", calib, "--observations", obs, "--out", page_norig])
    if Check(r.returncode == 0, "report without rig: exit %d: %s" % (r.returncode, r.stderr)):
        CheckPage(page_norig, calib_json, cameras, spacing=False)
    CheckRefusals(args.plumb, work, calib, obs, rig)
    CheckSingleCamera(args.plumb, work)

    if failures:
        print("%d check(s) failed; files in %s" % (len(failures), work), file=sys.stderr)
        return 1
    chromium = shutil.which(args.chromium)
    if chromium is None:
        print("SKIP: no %s (Debian package chromium): the page was not opened in a browser"
              % args.chromium)
        return 77
    CheckScreenshot(chromium, page, os.path.join(work, "report.png"), work)
    if failures:
        print("%d check(s) failed; files in %s" % (len(failures), work), file=sys.stderr)
        return 1
    print("report_test: all checks passed; page %s, screenshot %s" % (
        page, os.path.join(work, "report.png")))
    if not args.keep:
        for name in os.listdir(work):
            if name not in ("report.html", "report.png"):
                p = os.path.join(work, name)
                shutil.rmtree(p) if os.path.isdir(p) else os.remove(p)
    return 0


if __name__ == "__main__":
    sys.exit(Main())
