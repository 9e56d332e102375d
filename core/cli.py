"""What every command-line tool shares: an argparse parser whose errors are one line (UsageError),
and the parsing of the X,Y,YAW and MEAN[,SD] options."""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys

from core.errors import FgtipError


class UsageError(FgtipError):
    """A command-line option that cannot be used."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad option raises UsageError (one line, exit 2 from the tool's main)
    instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def parse_pose(text: str) -> tuple[float, float, float]:
    """'X,Y,YAW' -> (x [m], y [m], yaw [rad])."""
    try:
        vals = tuple(float(p) for p in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise UsageError(f"--pose: expected X,Y,YAW in metres and radians, got {text!r}")
    return vals


@contextlib.contextmanager
def quiet_native_stderr():
    """Silence fd 2 while a native library works: pybullet writes its build time (and URDF
    importer chatter) straight to it, and a tool's contract is one line on stderr for a bad input."""
    sys.stderr.flush()
    saved = os.dup(2)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def mean_sd(option: str, text: str | None, positive: bool = True) -> tuple[float, ...] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise FgtipError(f"{option}: expected MEAN[,SD] in metres, got {text!r}") from None
    if len(vals) not in (1, 2) or not all(math.isfinite(v) for v in vals):
        raise FgtipError(f"{option}: expected MEAN[,SD] in metres, got {text!r}")
    if positive and vals[0] <= 0:
        raise FgtipError(f"{option}: MEAN must be > 0, got {vals[0]:g}")
    if len(vals) == 2 and vals[1] < 0:
        raise FgtipError(f"{option}: SD must be >= 0, got {vals[1]:g}")
    return vals


def length_range(option: str, text: str | None) -> tuple[float, float] | None:
    """LO[,HI] in metres, 0 <= LO <= HI (one value: LO = HI)."""
    if text is None:
        return None
    try:
        vals = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise FgtipError(f"{option}: expected LO[,HI] in metres, got {text!r}") from None
    if len(vals) not in (1, 2) or not all(math.isfinite(v) and v >= 0 for v in vals):
        raise FgtipError(f"{option}: expected LO[,HI] in metres, each >= 0, got {text!r}")
    lo, hi = vals[0], vals[-1]
    if hi < lo:
        raise FgtipError(f"{option}: HI must be >= LO, got {text!r}")
    return lo, hi


def add_edge_arguments(ap) -> None:
    """--edge-radius LO[,HI], --contact-margin M and --edge-inset LO[,HI] on an argparse parser
    (read by edge_options)."""
    ap.add_argument("--edge-radius", metavar="LO[,HI]",
                    help="rounding [m] of the base edges the object tips on: it rolls on them (default: sharp)")
    ap.add_argument("--contact-margin", metavar="M", type=float, default=0.0,
                    help="part [m] of that rounding the cameras do not see (pybullet's contact margin; 0 on a real cell)")
    ap.add_argument("--edge-inset", metavar="LO[,HI]",
                    help="how far [m] the edge the object tips about is set in from the side face the cameras see, "
                         "without rolling: a fillet or chamfer it stands on the flat of, a foot (default: the face's)")


def edge_options(edge_radius: str | None, contact_margin: float, edge_inset: str | None = None) -> dict:
    """--edge-radius LO[,HI], --contact-margin M and --edge-inset LO[,HI] as EstimatorSettings fields."""
    if not (0.0 <= contact_margin < math.inf):
        raise FgtipError(f"--contact-margin: expected a length >= 0 in metres, got {contact_margin:g}")
    return {"edge_radius_range_m": length_range("--edge-radius", edge_radius), "contact_margin_m": contact_margin,
            "edge_inset_range_m": length_range("--edge-inset", edge_inset)}
