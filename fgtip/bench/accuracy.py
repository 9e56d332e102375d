"""Accuracy on the paper's four objects (synthetic, default noise), next to the paper's Table 2:
10 trials each, fused; x_c from a 0.5 mm prior (its error drawn) or from two pivots + width."""
from __future__ import annotations

import time

from fgtip.estimator import estimate
from fgtip.paper import TABLE2
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import PAPER_OBJECTS

PAPER = {name: {k: v[0] for k, v in row.items()} for name, row in TABLE2.items()}  # estimate means
MODES = {"x_c prior 0.5 mm": dict(x_c_prior_sd=5e-4, edges=("near",)),
         "two pivots, width 0.5 mm": dict(x_c_prior_sd=None, width_sd=5e-4, edges=("near", "far"))}


def run(trials: int = 10, seed: int = 0) -> dict:
    out = {}
    for mode, kw in MODES.items():
        for name, obj in PAPER_OBJECTS.items():
            t0 = time.perf_counter()
            ds = synthesize(obj, n_trials=trials, seed=seed, **kw)
            res = estimate(to_trial_set(ds), per_trial=False)
            gt = ds.meta["ground_truth"]
            row = {"seconds": time.perf_counter() - t0, "x_c_source": res.fused.x_c_source}
            # The prior that sets m's scale was drawn off the truth; its error in SDs explains m's.
            key = "x_c" if kw.get("x_c_prior_sd") else "width"
            row["prior_error_sd"] = (ds.meta[key]["mean"] - gt[key]) / ds.meta[key]["sd"]
            for k in ("m", "z_c", "mu_t"):
                e = res.fused.estimate(k)
                row[k] = {"mean": e.mean, "sd": e.sd, "truth": gt[k], "rel_err": (e.mean - gt[k]) / gt[k],
                          "paper": PAPER[name][k], "paper_rel_err": (PAPER[name][k] - gt[k]) / gt[k]}
            out.setdefault(mode, {})[name] = row
    return out


def report(r: dict) -> str:
    lines = []
    for mode, objs in r.items():
        lines.append(f"{mode}: 10 fused synthetic trials per object; fgtip estimate ± SD (rel err) | paper Table 2 (rel err)")
        for name, row in objs.items():
            cells = []
            for k, f in (("m", 1), ("z_c", 100), ("mu_t", 1)):
                c = row[k]
                cells.append(f"{k} {c['mean'] * f:.4g}±{c['sd'] * f:.2g} ({100 * c['rel_err']:+.2f}%) | "
                             f"{c['paper'] * f:.4g} ({100 * c['paper_rel_err']:+.1f}%)")
            lines.append(f"  {name:<11}" + "   ".join(cells) + f"   [prior off by {row['prior_error_sd']:+.1f} SD]")
    return "\n".join(lines)
