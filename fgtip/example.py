"""The main job until fgtip.session exists: generate the bundled example (the paper's box, three
press-and-pull trials and a push, default sensor noise, x_c prior 0.5 mm) and estimate it.

python -m fgtip.example [--out DIR] [--object NAME] [--seed S]"""
from __future__ import annotations

import argparse
import os
import sys

from fgtip.estimate import main as estimate_main
from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.objects import OBJECTS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fgtip.example")
    ap.add_argument("--out", default=os.path.join("runs", "example"))
    ap.add_argument("--object", default="box", choices=sorted(OBJECTS))
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    d = os.path.join(a.out, a.object)
    print(f"example: writing synthetic trials of the {a.object} to {d}")
    write_dataset(synthesize(OBJECTS[a.object], n_trials=3, seed=a.seed), d)
    print(f"example: python -m fgtip.estimate {d}")
    return estimate_main([d])


if __name__ == "__main__":
    sys.exit(main())
