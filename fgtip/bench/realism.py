"""Coverage under model error (python -m fgtip.bench coverage --realism [--seeds N, default 400]).

Seeded objects of the realistic generator (fgtip.synth.realism: the public release's cell and
layout, with pivot creep, finger skid, object compliance, a torque offset left in the data, the
press point moving between trials and a given x_c that is off), ten trials each. For fgtip and for
the baseline (the estimator as it was before the random-effects fusion: one joint graph, x_c
given with 0.5 mm) on the same data: the fraction of 95 % intervals that hold the truth, for one
trial alone and for the ten fused. The paper's four objects in turn.

Judged on a model of our own making: the generator draws the skid from the range that the
release's cell declares (tool.skid_frac), and the given x_c's error from the default SD that a
given x_c gets; the other error sources are not in the estimator's model.
"""
from __future__ import annotations

import dataclasses
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from fgtip.estimator import estimate
from fgtip.settings import EstimatorSettings
from fgtip.synth import realism
from fgtip.synth.dataset import to_trial_set
from fgtip.synth.objects import PAPER_OBJECTS

PARAMS = ("m", "z_c", "mu_t", "theta_star")
TRIALS = 10
BASELINE = dataclasses.replace(EstimatorSettings(), fusion="joint", x_c_given_sd=5e-4)


def one_seed(seed: int) -> dict:
    obj = list(PAPER_OBJECTS.values())[seed % len(PAPER_OBJECTS)]
    ds = realism.synthesize(obj, n_trials=TRIALS, seed=seed)
    ts = to_trial_set(ds, source=f"<realism seed {seed}>")
    single = dataclasses.replace(ts, trials=ts.trials[:1])
    gt = ds.meta["ground_truth"]
    out = {"seed": seed, "object": obj.name}
    for label, settings in (("", EstimatorSettings()), ("baseline_", BASELINE)):
        for kind, data in (("single", single), ("fused10", ts)):
            r = estimate(data, settings, per_trial=False)
            row = {}
            for p in PARAMS:
                e = r.fused.estimate(p)
                lo, hi = e.ci95
                row[p] = {"mean": e.mean, "sd": e.sd, "ci95": [lo, hi], "truth": gt[p], "hit": bool(lo <= gt[p] <= hi)}
            out[label + kind] = row
    return out


def run(seeds: int = 400, first_seed: int = 0, workers: int | None = None) -> dict:
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as ex:
        rows = list(ex.map(one_seed, range(first_seed, first_seed + seeds)))
    r = {"seeds": seeds, "first_seed": first_seed, "trials_per_seed": TRIALS, "seconds": time.perf_counter() - t0}
    for key in ("single", "fused10", "baseline_single", "baseline_fused10"):
        r[key] = {p: float(np.mean([row[key][p]["hit"] for row in rows])) for p in PARAMS}
    r["per_object"] = {}
    for name in PAPER_OBJECTS:
        sel = [row for row in rows if row["object"] == name]
        r["per_object"][name] = {key: {p: float(np.mean([row[key][p]["hit"] for row in sel])) for p in PARAMS}
                                 for key in ("single", "fused10", "baseline_single", "baseline_fused10")}
        r["per_object"][name]["median_rel_sd_fused10"] = {
            p: float(np.median([row["fused10"][p]["sd"] / abs(row["fused10"][p]["truth"]) for row in sel])) for p in PARAMS}
    r["rows"] = rows
    return r


def report(r: dict) -> str:
    lines = [f"coverage of 95 % intervals under model error (fgtip.synth.realism), {r['seeds']} seeded objects "
             f"x {r['trials_per_seed']} trials ({r['seconds']:.0f} s); baseline = one joint graph, x_c given 0.5 mm",
             f"  {'':<18}" + "".join(f"{p:>12}" for p in PARAMS)]
    for key in ("single", "baseline_single", "fused10", "baseline_fused10"):
        lines.append(f"  {key:<18}" + "".join(f"{100 * r[key][p]:>11.1f}%" for p in PARAMS))
    for name, v in r["per_object"].items():
        lines.append(f"  {name:<11} single " + " ".join(f"{p} {100 * v['single'][p]:.0f}%" for p in PARAMS)
                     + " | fused10 " + " ".join(f"{p} {100 * v['fused10'][p]:.0f}%" for p in PARAMS)
                     + " | fused10 SD " + " ".join(f"{p} {100 * v['median_rel_sd_fused10'][p]:.2f}%" for p in PARAMS))
    return "\n".join(lines)
