"""Uncertainty benchmark: coverage of the 95 % intervals and empirical SD vs the Cramer-Rao
bound over seeded synthetic trials (python -m fgtip.bench coverage [--seeds N])."""
from __future__ import annotations

import dataclasses
import time

from fgtip.synth import monte_carlo
from fgtip.synth.objects import OBJECTS

# (object, x_c prior SD): one where the x_c prior dominates m, one where the F/T noise does.
CONFIGS = (("box", 5e-4), ("heart", 5e-5))


def run(seeds: int = 200) -> dict:
    out = {}
    for name, sd in CONFIGS:
        t0 = time.perf_counter()
        stats = monte_carlo.run(OBJECTS[name], range(seeds), x_c_prior_sd=sd)
        out[f"{name}_xc_sd_{sd:g}"] = {"seeds": seeds, "seconds": time.perf_counter() - t0,
                                       "params": {k: dataclasses.asdict(v) for k, v in stats.items()}}
    return out


def report(r: dict) -> str:
    lines = []
    for key, v in r.items():
        stats = {k: monte_carlo.ParamStats(**p) for k, p in v["params"].items()}
        lines.append(f"{key}: {v['seeds']} seeded trials ({v['seconds']:.0f} s)")
        lines.append(monte_carlo.table(stats))
    return "\n".join(lines)
