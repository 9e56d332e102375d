"""Small synthetic datasets shared by the tests."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.generator import TrialSpec
from fgtip.synth.objects import OBJECTS

FAST = dataclasses.replace(TrialSpec(), speed=0.01)  # shorter trials, same physics


def make_dir(path, obj="box", n_trials=1, seed=0, gz=False, **kw) -> str:
    kw.setdefault("spec", FAST)
    ds = synthesize(OBJECTS[obj], n_trials=n_trials, seed=seed, **kw)
    return write_dataset(ds, str(path), gz=gz)


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd)


def load_json(path) -> dict:
    with open(path) as f:
        return json.load(f)


def rewrite_csv(path, fn):
    """Apply fn to the list of lines of a plain CSV."""
    with open(path) as f:
        lines = f.read().splitlines()
    lines = fn(lines)
    with open(path, "w") as f:
        f.write("\n".join(lines) + ("\n" if lines else ""))


def edit_json(path, fn):
    d = load_json(path)
    fn(d)
    with open(path, "w") as f:
        json.dump(d, f)
