"""python -m fgtip.estimate DIR [DIR ...] [--out FILE] [--x-c MEAN[,SD]] [--width MEAN[,SD]]

Offline estimate from trial directories (one object each): writes report.json and prints a table.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys

from fgtip.cli_args import mean_sd
from fgtip.errors import FgtipError
from fgtip.estimator import estimate
from fgtip.report import build_report, format_table
from fgtip.settings import EstimatorSettings
from fgtip.trial.reader import read_trial_set
from fgtip.trial.writer import write_json


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m fgtip.estimate", description=__doc__.split("\n\n")[1])
    ap.add_argument("dirs", nargs="+", metavar="DIR", help="trial directory of one object")
    ap.add_argument("--out", metavar="FILE", help="report path (default DIR/report.json); with several DIRs a directory")
    ap.add_argument("--x-c", metavar="MEAN[,SD]", help="prior on x_c [m] from the near edge; overrides meta.json")
    ap.add_argument("--width", metavar="MEAN[,SD]", help="footprint width [m] along x_O; overrides meta.json")
    ap.add_argument("--filter", action="store_true", help="fit the median + Savitzky-Golay filtered wrench")
    ap.add_argument("--quiet", action="store_true", help="no table")
    return ap


def out_path(args, d: str) -> str:
    if args.out is None:
        return os.path.join(d, "report.json")
    if len(args.dirs) == 1:
        return args.out
    os.makedirs(args.out, exist_ok=True)
    return os.path.join(args.out, os.path.basename(os.path.normpath(d)) + ".json")


def run_one(args, d: str, settings: EstimatorSettings) -> dict:
    ts = read_trial_set(d)
    res = estimate(ts, settings, x_c=mean_sd("--x-c", args.x_c), width=mean_sd("--width", args.width))
    if res.fused is None:
        why = "; ".join(r for _, r in res.rejected) or "no usable trial"
        raise FgtipError(f"{d}: no estimate: {why}")
    rep = build_report(res, ts)
    path = out_path(args, d)
    write_json(path, rep)
    if not args.quiet:
        print(format_table(rep))
        print(f"  report: {path}")
    return rep


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    settings = dataclasses.replace(EstimatorSettings(), filter_fit=args.filter)
    status = 0
    for d in args.dirs:
        try:
            mean_sd("--x-c", args.x_c), mean_sd("--width", args.width)
            run_one(args, d, settings)
        except FgtipError as e:
            print(f"error: {e}", file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
