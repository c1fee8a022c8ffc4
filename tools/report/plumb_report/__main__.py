# SPDX-License-Identifier: Apache-2.0
"""`python -m plumb_report CALIB.json --observations OBS.csv [--rig RIG.yaml] --out report.html`."""
import argparse
import os
import sys
import tempfile


def Main(argv):
    parser = argparse.ArgumentParser(
        prog="plumb report",
        description="Writes a self-contained HTML report of CALIB.json with OBS.csv.")
    parser.add_argument("calib", metavar="CALIB.json")
    parser.add_argument("--observations", required=True, metavar="OBS.csv")
    parser.add_argument("--rig", metavar="RIG.yaml")
    parser.add_argument("--out", required=True, metavar="report.html")
    args = parser.parse_args(argv)
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
        import yaml  # noqa: F401
    except ImportError as e:
        print("plumb report: %s is missing for %s: run tools/setup.sh (or pip install "
              "matplotlib numpy pyyaml into that Python)" % (e.name, sys.executable),
              file=sys.stderr)
        return 1
    from . import inputs, report

    out_dir = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(out_dir) or not os.access(out_dir, os.W_OK):
        print("plumb report: %s: cannot write there (no such folder or not writable)" % args.out,
              file=sys.stderr)
        return 1
    try:
        calib = inputs.ReadCalibration(args.calib)
        obs = inputs.ReadObservations(args.observations)
        rig = inputs.ReadRig(args.rig) if args.rig else None
        inputs.CheckConsistent(calib, obs, rig)
    except inputs.InputError as e:
        print("plumb report: %s" % e, file=sys.stderr)
        return 1
    used = "%s, %s%s" % (os.path.basename(args.calib), os.path.basename(args.observations),
                         ", " + os.path.basename(args.rig) if args.rig else " (no RIG.yaml)")
    try:
        text = report.Build(calib, obs, rig, used)
    except Exception as e:  # A bug of the generator: say so instead of a bare traceback.
        import traceback

        traceback.print_exc()
        print("plumb report: internal error of the report generator (%s: %s) on %s; please "
              "report it with these files" % (type(e).__name__, e, args.calib), file=sys.stderr)
        return 1
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=".report-", suffix=".html", dir=out_dir)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it 0600; a report is for reading.
        os.replace(tmp, args.out)
    except OSError as e:
        print("plumb report: %s: cannot write (%s)" % (args.out, e.strerror), file=sys.stderr)
        if tmp is not None and os.path.exists(tmp):
            os.remove(tmp)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(Main(sys.argv[1:]))
