"""python -m fgtip.importers.press_pull SRC_DIR --object box|heart|flashlight|monitor --out DIR

The public release of the press-and-pull paper (github hylander2126/press-pull-tipping,
code/data/<object>/) as an fgtip.trial/1 directory: its trial_XX_{ft,pose}.csv.gz and
push_ft.csv.gz are copied as they are (fgtip reads them: the hold logged again at the reversal,
the push without a pose stream) and meta.json is written from the release's cell and objects.

The release has no meta.json. Its cell and objects, from its code and data (2026-12):
- pivot: the controller's arc centre (0.61, 0, 0) m in {B}, the edge along y_B, tipping towards
  the robot: x_O = (-1, 0, 0), so y_O = z_O x x_O = (0, -1, 0). Objects are placed on that line by
  hand; the arc's circle fit locates the pivot, this is its prior (PIVOT_SD_M).
- the wrench origin (the distal sensor face) has the fingertip ball's orientation and sits
  0.0866512 m behind the ball centre along the tool's +x: tip_T_sensor = ((-0.0866512, 0, 0), I).
- F/T about 470 Hz and fingertip pose about 80 Hz, on separate clocks from one time origin.
- the finger is held world-fixed and relies on its compliant tip rolling: the contact skids by
  a fraction of r theta in [0, 1] (tool.skid_frac), r assumed 10 mm (the release does not say);
  tip and faces give by 1e-5 to 5e-5 m/N (tool.pad_compliance_m_per_N, assumed).
- x_c is the release's known horizontal CoM distance (its objects.py); ground truth from CAD and a
  scale; mu_t's truth is the release's own push resolved with the scale mass. The monitor's CoM
  is known to about 1 cm, so its x_c carries that SD; the others are "given" (the default SD).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import sys

from core.errors import FgtipError, TrialFormatError
from core.trial.reader import TRIAL_FILE, find_file
from core.trial.records import SCHEMA
from core.trial.writer import write_json

LAYOUT = "press-pull-tipping"
PIVOT_POINT = (0.61, 0.0, 0.0)  # [m] in {B}
PIVOT_AXIS = (0.0, -1.0, 0.0)
PIVOT_SD_M = 5e-3  # hand placement against the nominal edge line
PIVOT_SD_Z_M = 5e-4  # the edge is on the table plane; a short arc alone leaves its height to mm
BALL_TO_WRENCH_ORIGIN_M = 0.0866512  # along the tool's +x, towards the sensor: behind the ball
GRAVITY = 9.81
# The finger is world-fixed (the paper's Sec. 2.3) on a compliant fingertip that rolls part of
# the way: the contact skids along the face by a fraction of r theta, somewhere in [0, 1]. The
# release does not give the ball's radius; 10 mm is assumed.
FINGERTIP_RADIUS_M = 0.010
SKID_FRAC = (0.0, 1.0)
# The compliant fingertip and the objects' faces give under the load; neither stiffness is in the
# release: 2e4-1e5 N/m (a silicone tip, a thin acrylic or printed face) is assumed.
PAD_COMPLIANCE_M_PER_N = (1e-5, 5e-5)


# x_c [m] (sd None: given), and the truth: m [kg], z_c [m], mu_t
OBJECTS = {
    "box": {"x_c": 0.05, "x_c_sd": None, "m": 0.676, "z_c": 0.15, "mu_t": 0.1559},
    "heart": {"x_c": 0.0458, "x_c_sd": None, "m": 0.239, "z_c": 0.10, "mu_t": 0.2558},
    "flashlight": {"x_c": 0.028, "x_c_sd": None, "m": 0.387, "z_c": 0.0938, "mu_t": 0.2396},
    "monitor": {"x_c": 0.06, "x_c_sd": 0.01, "m": 5.04, "z_c": 0.232, "mu_t": 0.6427},
}


def cell_meta() -> dict:
    """The release cell's part of meta.json: frames, the nominal pivot and the finger."""
    return {
        "schema": SCHEMA, "gravity": GRAVITY, "fingertip_radius": FINGERTIP_RADIUS_M,
        "tip_T_sensor": {"xyz": [-BALL_TO_WRENCH_ORIGIN_M, 0.0, 0.0], "qxyzw": [0.0, 0.0, 0.0, 1.0]},
        "pivot": {"point": list(PIVOT_POINT), "axis": list(PIVOT_AXIS), "sd_m": PIVOT_SD_M, "sd_z_m": PIVOT_SD_Z_M},
        "tool": {"skid_frac": list(SKID_FRAC), "pad_compliance_m_per_N": list(PAD_COMPLIANCE_M_PER_N)},
    }


def release_meta(obj: str) -> dict:
    """meta.json (fgtip.trial/1) for one of the release's objects."""
    if obj not in OBJECTS:
        raise FgtipError(f"--object: expected one of {', '.join(OBJECTS)}, got {obj!r}")
    o = OBJECTS[obj]
    x_c = {"mean": o["x_c"]} if o["x_c_sd"] is None else {"mean": o["x_c"], "sd": o["x_c_sd"]}
    return {
        **cell_meta(), "object": obj,
        "x_c": x_c,
        "ground_truth": {"m": o["m"], "z_c": o["z_c"], "x_c": o["x_c"], "mu_t": o["mu_t"],
                         "theta_star": math.atan2(o["x_c"], o["z_c"])},
        "source": {"layout": LAYOUT},
    }


def release_files(src: str) -> list[str]:
    """The release's files in src: trial_XX_{ft,pose}.csv[.gz] and push_ft.csv[.gz]."""
    if not os.path.isdir(src):
        raise TrialFormatError(f"{src}: not a directory")
    names = sorted(os.listdir(src))
    trials = [n for n in names if TRIAL_FILE.match(n)]
    if not trials:
        raise TrialFormatError(f"{src}: no trial_XX_ft.csv[.gz] files (the release's code/data/<object>/)")
    out = []
    for n in trials:
        stem = n.split("_ft.csv")[0]
        pose = find_file(src, f"{stem}_pose")
        if pose is None:
            raise TrialFormatError(f"{os.path.join(src, stem + '_pose.csv.gz')}: missing (its {n} exists)")
        out += [os.path.join(src, n), pose]
    push = find_file(src, "push_ft")
    return out + ([push] if push else [])


def import_release(src: str, obj: str, out: str) -> str:
    """Copy the release's files into out with a meta.json. Returns out."""
    meta = release_meta(obj)
    files = release_files(src)
    if os.path.exists(out) and os.listdir(out):
        raise FgtipError(f"--out: {out} is not empty")
    os.makedirs(out, exist_ok=True)
    for f in files:
        shutil.copyfile(f, os.path.join(out, os.path.basename(f)))
    write_json(os.path.join(out, "meta.json"), meta)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fgtip.importers.press_pull",
                                 description="The public press-and-pull release's folder -> an fgtip trial directory")
    ap.add_argument("src", metavar="SRC_DIR", help="the release's code/data/<object>/ folder")
    ap.add_argument("--object", required=True, choices=sorted(OBJECTS))
    ap.add_argument("--out", required=True, metavar="DIR")
    a = ap.parse_args(argv)
    try:
        print(import_release(a.src, a.object, a.out))
    except FgtipError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
