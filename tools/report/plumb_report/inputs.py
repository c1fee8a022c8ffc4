# SPDX-License-Identifier: Apache-2.0
"""Reads CALIB.json, OBS.csv and RIG.yaml for the report and checks that they belong together.

Every problem raises InputError with a message naming the file, the row or key and the camera.
"""
import csv
import io
import json
import math

import numpy as np


class InputError(Exception):
    """Bad or mismatched input: the message says what and where."""


class Camera:
    """One camera of CALIB.json (the keys the report uses; the raw dict stays in `raw`)."""

    def __init__(self, raw, source, index):
        key = "%s: cameras[%d]" % (source, index)
        try:
            self.id = str(raw["id"])
            self.width, self.height = (int(v) for v in raw["image_size"])
            self.K = np.array(raw["K"], dtype=float).reshape(3, 3)
            self.dist = np.array(raw["dist"], dtype=float).reshape(5)
            self.R = np.array(raw["R_cam_from_world"], dtype=float).reshape(3, 3)
            self.t = np.array(raw["t_cam_from_world"], dtype=float).reshape(3)
        except (KeyError, TypeError, ValueError) as e:
            raise InputError("%s: missing or malformed key (%s)" % (key, e)) from None
        self.calibrated = bool(raw.get("calibrated", True))
        self.raw = raw

    @property
    def center_world(self):
        return -self.R.T @ self.t


class Calibration:
    """CALIB.json: the cameras and the top-level keys as they are."""

    def __init__(self, raw, source):
        if not isinstance(raw, dict):
            raise InputError("%s: expected a JSON object at the top" % source)
        if not isinstance(raw.get("cameras"), list):
            raise InputError("%s: cameras: missing or not an array" % source)
        self.raw = raw
        self.source = source
        self.cameras = [Camera(c, source, i) for i, c in enumerate(raw["cameras"])]
        # null (a coordinate that was not finite) reads as NaN, and such a point is not drawn.
        points = np.array(
            [[math.nan if v is None else float(v) for v in p]
             for p in raw.get("fixed_points_world", []) or []], dtype=float
        ).reshape(-1, 3)
        self.fixed_points = points[np.all(np.isfinite(points), axis=1)]
        self.suggested = raw.get("suggested_hangings", []) or []

    def camera(self, camera_id):
        for c in self.cameras:
            if c.id == camera_id:
                return c
        return None


def _ReadText(path):
    """The file's text (UTF-8, a byte-order mark dropped); InputError naming it otherwise."""
    try:
        with open(path, "rb") as f:
            return f.read().decode("utf-8-sig")
    except OSError as e:
        raise InputError("%s: cannot read (%s)" % (path, e.strerror)) from None
    except UnicodeDecodeError:
        raise InputError("%s: not UTF-8 text" % path) from None


def ReadCalibration(path):
    text = _ReadText(path)
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError("%s: not valid JSON: %s" % (path, e)) from None
    return Calibration(raw, path)


class Observations:
    """OBS.csv as arrays, one entry per row: camera (id text), instant, bead, u, v, hanging."""

    def __init__(self, camera, instant, bead, uv, hanging, source):
        self.camera = np.array(camera, dtype=object)
        self.instant = np.array(instant, dtype=np.int64)
        self.bead = np.array(bead, dtype=np.int64)
        self.uv = np.array(uv, dtype=float).reshape(-1, 2)
        self.hanging = np.array(hanging, dtype=np.int64)
        self.source = source

    def __len__(self):
        return len(self.instant)

    def camera_ids(self):
        return sorted(set(self.camera.tolist()))


def _Int(text, what, where):
    try:
        return int(text)
    except ValueError:
        raise InputError("%s: %s '%s' is not an integer" % (where, what, text)) from None


def _Float(text, what, where):
    try:
        v = float(text)
    except ValueError:
        raise InputError("%s: %s '%s' is not a number" % (where, what, text)) from None
    if not math.isfinite(v):
        raise InputError("%s: %s '%s' is not finite" % (where, what, text))
    return v


def ReadObservations(path):
    """OBS.csv of the offline contract (the rules of solver/io/observations_csv.h)."""
    text = _ReadText(path)
    lines = [
        (n, line)
        for n, line in enumerate(io.StringIO(text, newline=None).read().split("\n"), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise InputError("%s: empty, expected the header camera,instant,bead,u,v" % path)
    rows = list(csv.reader([line for _, line in lines], skipinitialspace=True))
    header = [h.strip().lower() for h in rows[0]]
    where = "%s:%d" % (path, lines[0][0])
    for name in ("camera", "instant", "bead", "u", "v"):
        if header.count(name) != 1:
            raise InputError(
                "%s: the header needs exactly one column '%s' (it reads %s)"
                % (where, name, ",".join(header))
            )
    col = {name: header.index(name) for name in header if header.count(name) == 1}
    cams, instants, beads, uv, hangings = [], [], [], [], []
    seen = set()
    hanging_of_instant = {}
    for (n, _), row in zip(lines[1:], rows[1:]):
        where = "%s:%d" % (path, n)
        row = [f.strip() for f in row]
        if len(row) != len(header):
            raise InputError(
                "%s: %d fields, the header has %d" % (where, len(row), len(header))
            )
        cam = row[col["camera"]]
        if not cam:
            raise InputError("%s: empty camera" % where)
        instant = _Int(row[col["instant"]], "instant", where)
        bead = _Int(row[col["bead"]], "bead", where)
        if bead < 0:
            raise InputError("%s: bead %d is negative" % (where, bead))
        u = _Float(row[col["u"]], "u", where)
        v = _Float(row[col["v"]], "v", where)
        hanging = 0
        if "hanging" in col and row[col["hanging"]]:
            hanging = _Int(row[col["hanging"]], "hanging", where)
        if (cam, instant, bead) in seen:
            raise InputError(
                "%s: camera '%s' instant %d bead %d appears twice" % (where, cam, instant, bead)
            )
        seen.add((cam, instant, bead))
        if hanging_of_instant.setdefault(instant, hanging) != hanging:
            raise InputError(
                "%s: instant %d has two hangings (%d and %d)"
                % (where, instant, hanging_of_instant[instant], hanging)
            )
        cams.append(cam)
        instants.append(instant)
        beads.append(bead)
        uv.append((u, v))
        hangings.append(hanging)
    return Observations(cams, instants, beads, uv, hangings, path)


class Rig:
    """RIG.yaml: bead distances (metres from the fixed point) and camera ids with image sizes."""

    def __init__(self, bead_distances, cameras, motion, source):
        self.bead_distances = np.array(bead_distances, dtype=float)
        self.motion = motion  # fixed_point | free (a wand: distances from bead 0)
        self.cameras = cameras  # [(id, (w, h))]
        self.source = source


def ReadRig(path):
    import yaml  # PyYAML is in the project venv (tools/setup.sh).

    text = _ReadText(path)
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise InputError("%s: not valid YAML: %s" % (path, e)) from None
    try:
        distances = [float(d) for d in raw["string"]["bead_distances_m"]]
        cameras = [(str(c["id"]), tuple(int(v) for v in c["image_size"])) for c in raw["cameras"]]
        motion = str(raw["string"].get("motion", "fixed_point"))
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(
            "%s: expected string.bead_distances_m and cameras[].id/image_size (%s)" % (path, e)
        ) from None
    return Rig(distances, cameras, motion, path)


def CheckConsistent(calib, obs, rig=None):
    """Refuses a CALIB.json that is not the calibration of these observations (and rig)."""
    calib_ids = [c.id for c in calib.cameras]
    obs_ids = obs.camera_ids()
    only_obs = [c for c in obs_ids if c not in calib_ids]
    # A camera that never saw the string is in CALIB.json (not calibrated) but not in OBS.csv.
    only_calib = [c.id for c in calib.cameras if c.calibrated and c.id not in obs_ids]
    if only_obs or only_calib:
        parts = []
        if only_obs:
            parts.append("in %s but not in %s: %s" % (obs.source, calib.source, ", ".join(only_obs)))
        if only_calib:
            parts.append(
                "calibrated in %s but without observations in %s: %s"
                % (calib.source, obs.source, ", ".join(only_calib))
            )
        raise InputError(
            "%s does not match the observations, the cameras differ (%s)"
            % (calib.source, "; ".join(parts))
        )
    outside = []
    for c in calib.cameras:
        sel = obs.camera == c.id
        if not np.any(sel):
            continue
        uv = obs.uv[sel]
        bad = (
            (uv[:, 0] < -0.5)
            | (uv[:, 1] < -0.5)
            | (uv[:, 0] > c.width - 0.5)
            | (uv[:, 1] > c.height - 0.5)
        )
        if np.any(bad):
            outside.append(
                "camera '%s': %d of %d beads outside its image_size %dx%d (up to u %.1f, v %.1f)"
                % (c.id, int(bad.sum()), len(uv), c.width, c.height, uv[:, 0].max(), uv[:, 1].max())
            )
    if outside:
        raise InputError(
            "%s does not match the observations, the image sizes differ: %s"
            % (calib.source, "; ".join(outside))
        )
    if obs.bead.size and rig is not None and obs.bead.max() >= len(rig.bead_distances):
        raise InputError(
            "%s: bead %d, but %s has %d beads"
            % (obs.source, int(obs.bead.max()), rig.source, len(rig.bead_distances))
        )
    if rig is None:
        return
    rig_ids = [i for i, _ in rig.cameras]
    if sorted(rig_ids) != sorted(calib_ids):
        raise InputError(
            "%s does not match %s, the cameras differ (only in the rig: %s; only in the "
            "calibration: %s)"
            % (
                calib.source,
                rig.source,
                ", ".join(c for c in rig_ids if c not in calib_ids) or "none",
                ", ".join(c for c in calib_ids if c not in rig_ids) or "none",
            )
        )
    sizes = []
    for cam_id, size in rig.cameras:
        c = calib.camera(cam_id)
        if (c.width, c.height) != size:
            sizes.append(
                "camera '%s': %dx%d in the rig, %dx%d in the calibration"
                % (cam_id, size[0], size[1], c.width, c.height)
            )
    if sizes:
        raise InputError(
            "%s does not match %s, the image sizes differ: %s"
            % (calib.source, rig.source, "; ".join(sizes))
        )
