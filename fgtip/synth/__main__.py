"""python -m fgtip.synth OBJECT --out DIR [--trials N] [--seed S] [--noise on|off] [--edges near|both]
[--x-c-sd SD|none] [--width-sd SD|none] [--no-push] [--no-return] [--yaw RAD] [--plain]
[--realism [--layout fgtip|press-pull-tipping]]

Writes a synthetic trial directory with known truth (meta.json ground_truth). --realism: the
realistic generator (fgtip.synth.realism: the public release's cell with the error sources of a
real one); --layout press-pull-tipping writes it as the release lays out its folders (no
meta.json, push F/T only)."""
from __future__ import annotations

import argparse
import dataclasses
import sys

from core.noise import NoiseModel
from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.generator import TrialSpec
from fgtip.synth.objects import OBJECTS


def sd_or_none(text: str) -> float | None:
    return None if text == "none" else float(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fgtip.synth")
    ap.add_argument("object", choices=sorted(OBJECTS))
    ap.add_argument("--out", required=True)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise", choices=("on", "off"), default="on")
    ap.add_argument("--edges", choices=("near", "both"), default="near")
    ap.add_argument("--x-c-sd", type=sd_or_none, default=5e-4, help="x_c prior SD [m], or none")
    ap.add_argument("--width-sd", type=sd_or_none, default=None, help="width SD [m], or none")
    ap.add_argument("--yaw", type=float, default=0.0)
    ap.add_argument("--no-push", action="store_true")
    ap.add_argument("--no-return", action="store_true")
    ap.add_argument("--plain", action="store_true", help="write .csv instead of .csv.gz")
    ap.add_argument("--realism", action="store_true", help="the realistic generator (model error), release cell")
    ap.add_argument("--layout", choices=("fgtip", "press-pull-tipping"), default="fgtip",
                    help="with --realism: press-pull-tipping writes the public release's layout")
    a = ap.parse_args(argv)
    if a.realism:
        from fgtip.synth import realism
        if a.edges != "near" or a.yaw or a.no_return:
            ap.error("--realism: the release's cell tips over the near edge, at yaw 0, with a return")
        ds = realism.synthesize(OBJECTS[a.object], a.trials, a.seed, noise=NoiseModel() if a.noise == "on" else NoiseModel.off(),
                                push=not a.no_push)
        if a.layout == "press-pull-tipping":
            print(realism.write_release_layout(ds, a.out))
        else:
            print(write_dataset(ds, a.out, gz=not a.plain))
        return 0
    if a.layout != "fgtip":
        ap.error("--layout press-pull-tipping goes with --realism")
    spec = dataclasses.replace(TrialSpec(), yaw=a.yaw, with_return=not a.no_return)
    ds = synthesize(OBJECTS[a.object], a.trials, a.seed, NoiseModel() if a.noise == "on" else NoiseModel.off(),
                    spec, x_c_prior_sd=a.x_c_sd, width_sd=a.width_sd,
                    edges=("near", "far") if a.edges == "both" else ("near",), push=not a.no_push)
    print(write_dataset(ds, a.out, gz=not a.plain))
    return 0


if __name__ == "__main__":
    sys.exit(main())
