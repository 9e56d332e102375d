"""python -m fgtip.estimate DIR [DIR ...] [--out FILE] [--x-c MEAN[,SD]] [--width MEAN[,SD]]
[--edge-radius LO[,HI] [--contact-margin M]] [--layout fgtip|press-pull-tipping --object NAME]

Offline estimate from trial directories (one object each): writes report.json and prints a table.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

from core.cli import add_edge_arguments, edge_options, mean_sd
from core.errors import FgtipError
from core.trial.reader import read_trial_set
from core.trial.writer import write_json
from fgtip.estimator import estimate
from fgtip.importers.press_pull import LAYOUT, release_meta
from fgtip.importers.press_pull import OBJECTS as RELEASE_OBJECTS
from fgtip.report import build_report, format_table
from fgtip.settings import EstimatorSettings


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m fgtip.estimate", description=__doc__.split("\n\n")[1])
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="trial directory of one object")
    ap.add_argument("--out", metavar="FILE", help="report path (default DIR/report.json); with several DIRs a directory")
    ap.add_argument("--x-c", metavar="MEAN[,SD]", help="prior on x_c [m] from the near edge; overrides meta.json")
    ap.add_argument("--width", metavar="MEAN[,SD]", help="footprint width [m] along x_O; overrides meta.json")
    ap.add_argument("--filter", action="store_true", help="fit the median + Savitzky-Golay filtered wrench")
    add_edge_arguments(ap)
    ap.add_argument("--layout", choices=("fgtip", LAYOUT), default="fgtip",
                    help=f"{LAYOUT}: the public release's folder as it is (no meta.json; needs --object)")
    ap.add_argument("--object", help=f"with --layout {LAYOUT}: {', '.join(RELEASE_OBJECTS)}")
    ap.add_argument("--quiet", action="store_true", help="no table")
    return ap


def out_path(args, d: str) -> str:
    if args.out is None:
        return os.path.join(d, "report.json")
    if len(args.dirs) == 1:
        parent = os.path.dirname(os.path.abspath(args.out))
    else:
        parent = args.out
    try:
        os.makedirs(parent, exist_ok=True)
    except OSError as e:
        raise FgtipError(f"--out: cannot create {parent} ({e.strerror})") from None
    return args.out if len(args.dirs) == 1 else os.path.join(args.out, os.path.basename(os.path.normpath(d)) + ".json")


def run_one(args, d: str, settings: EstimatorSettings) -> dict:
    ts = read_trial_set(d, release_meta(args.object) if args.layout == LAYOUT else None)
    res = estimate(ts, settings, x_c=mean_sd("--x-c", args.x_c), width=mean_sd("--width", args.width))
    if res.fused is None:
        why = "; ".join(r for _, r in res.rejected) or "no usable trial"
        raise FgtipError(f"{d}: no estimate: {why}")
    rep = build_report(res, ts)
    path = out_path(args, d)
    try:
        write_json(path, rep)
    except OSError as e:
        raise FgtipError(f"--out: cannot write {path} ({e.strerror})") from None
    if not args.quiet:
        print(format_table(rep))
        print(f"  report: {path}")
    return rep


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        edge = edge_options(args.edge_radius, args.contact_margin, args.edge_inset)
    except FgtipError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    settings = dataclasses.replace(EstimatorSettings(), filter_fit=args.filter, **edge)
    status = 0
    for d in args.dirs:
        try:
            mean_sd("--x-c", args.x_c), mean_sd("--width", args.width)
            if args.layout == LAYOUT and args.object is None:
                raise FgtipError(f"--layout {LAYOUT}: needs --object ({', '.join(RELEASE_OBJECTS)})")
            run_one(args, d, settings)
        except FgtipError as e:
            print(f"error: {e}", file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
