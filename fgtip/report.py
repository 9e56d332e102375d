"""report.json (schema fgtip.report/1, docs/design.md "Contracts")."""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from core.trial.records import TrialSet
from fgtip import __version__
from fgtip.estimator import Result
from fgtip.graph.posterior import Posterior

SCHEMA = "fgtip.report/1"
REPORTED = ("m", "z_c", "x_c", "mu_t", "theta_star")


def estimates_dict(post: Posterior) -> dict:
    est = post.estimates()
    return {k: est[k].as_dict() for k in REPORTED}


def reported_covariance(post: Posterior) -> dict:
    """Covariance and correlation of what is identified: the object variables, or (m x_c, m z_c)."""
    if post.identified:
        names, cov = list(post.names), post.cov
    else:
        v = dict(zip(post.names, post.mean))
        J = np.zeros((2, len(post.names)))
        J[0, post.index("m")], J[0, post.index("x_c")] = v["x_c"], v["m"]
        J[1, post.index("m")], J[1, post.index("z_c")] = v["z_c"], v["m"]
        names, cov = ["m_x_c", "m_z_c"], J @ post.cov @ J.T
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    return {"names": names, "matrix": cov.tolist(), "correlation": (cov / np.outer(sd, sd)).tolist()}


def identifiability_statement(res: Result, post: Posterior | None) -> str:
    base = "Press-and-pull observes m*x_c and m*z_c (theta* = atan2(x_c, z_c)); "
    if post is None:
        return base + "no trial could be estimated."
    if not post.identified:
        return base + ("m needs a length: neither an x_c prior nor trials over both edges with the width were given, "
                       "so m, x_c, z_c and mu_t are not identified.")
    src = post.x_c_source
    if src == "two_pivots":
        w = res.priors.width
        return base + ("m = (A + A')/W from trials over both edges with the footprint width "
                       f"W = {w.mean:.4f} +/- {w.sd:.4f} m; mu_t carries m's uncertainty.")
    x = res.priors.x_c
    how = "given without an SD; assumed" if src == "given" else "prior"
    return base + (f"m comes from the x_c {how} {x.mean:.4f} +/- {x.sd:.4f} m, so m's relative SD is at least x_c's "
                   f"({100 * x.sd / x.mean:.2f} %); mu_t carries m's uncertainty.")


def trial_entry(res: Result, idx: int) -> dict:
    p = res.prepared[idx]
    post = res.per_trial.get(idx)
    attempts = [{"press_N": round(p.press_N, 4), "outcome": "tipped", "source": "measured"}]
    d = {"index": idx, "status": "ok", "edge": "far" if p.far_edge else "near",
         "estimates": estimates_dict(post) if post else None,
         "press_attempts": attempts, "max_tilt_rad": p.max_tilt, "duration_s": p.duration_s,
         "lifted_samples": len(p.block), "hysteresis_cancelled": p.has_return}
    if post is not None and idx in post.nuisance:
        d["nuisance"] = post.nuisance[idx]
        d["noise"] = post.noise[idx]
    c = res.predictive.get(idx)
    if c is not None:  # the posterior predictive check (fgtip.graph.predictive)
        d["predictive"] = c.as_dict()
    s = res.summaries.get(idx)
    if s is not None:  # extension: what the trial showed of the model being wrong
        A, B = s.phi
        d["discrepancy"] = {
            "widened": bool(s.discrepancy.flags), "flags": list(s.discrepancy.flags),
            "sd_rel": {k: {"m_g_x_arm": sa / abs(A), "m_g_z_c": sb / abs(B)}
                       for k, (sa, sb) in s.discrepancy.parts_sd.items()}}
    return d


def build_report(res: Result, ts: TrialSet, driver: str = "offline") -> dict:
    post = res.fused
    trials = []
    for tr in ts.trials:
        if tr.index in res.prepared:
            e = trial_entry(res, tr.index)
            if tr.attempts:
                e["press_attempts"] = list(tr.attempts)
            trials.append(e)
    for idx, why in res.rejected:
        trials.append({"index": idx, "status": "rejected", "reason": why, "estimates": None,
                       "press_attempts": [], "max_tilt_rad": None, "duration_s": None})
    trials.sort(key=lambda d: d["index"])
    rep = {
        "schema": SCHEMA,
        "object": ts.meta.object or os.path.basename(os.path.normpath(ts.path)),
        "driver": driver,
        "fgtip_version": __version__,
        "settings": dataclasses.asdict(res.settings),
        "estimates": (estimates_dict(post) if post
                      else {k: {"mean": None, "sd": None, "ci95": None, "unit": ""} for k in REPORTED}),
        "combinations": ({k: post.estimate(k).as_dict() for k in ("m_x_c", "m_z_c")} if post else {}),
        "covariance": reported_covariance(post) if post else None,
        "x_c_source": post.x_c_source if post else None,
        "identifiability": identifiability_statement(res, post),
        "trials": trials,
        "mode1": None if res.slip is None else {
            "f_t_N": res.slip.f_t, "f_t_sd_N": res.slip.f_t_sd, "f_down_N": res.slip.f_down,
            "slip_onset_s": res.slip.knee_t, "plateau_slope_N_per_s": res.slip.plateau_slope},
        "fusion": "joint" if not res.summaries else "random_effects",
        "between_trial_sd": dict(res.between_trial_sd),  # extension: the trials' scatter beyond their own SDs
        "ground_truth": ts.meta.ground_truth,
        "warnings": list(res.warnings),
    }
    if post is not None and not post.converged:
        rep["warnings"].append("solver did not converge")
    return rep


def format_table(rep: dict) -> str:
    gt = rep.get("ground_truth") or {}
    n_ok = sum(t["status"] == "ok" for t in rep["trials"])
    lines = [f"{rep['object']}: {n_ok}/{len(rep['trials'])} trials used, x_c from {rep['x_c_source'] or '-'}"]
    lines.append(f"  {'':<17}{'estimate':>11} {'± SD':<10}{'95 % interval':<23}{'truth':>9}{'rel err':>9}")
    scale = {"m": (1, "kg"), "z_c": (100, "cm"), "x_c": (100, "cm"), "mu_t": (1, ""), "theta_star": (180 / math.pi, "deg")}
    for k, e in rep["estimates"].items():
        f, unit = scale[k]
        label = f"{k} [{unit}]" if unit else k
        if e["mean"] is None:
            lines.append(f"  {label:<17}{'not identified':>14}")
            continue
        t = gt.get(k)
        truth = f"{t * f:9.4g}" if isinstance(t, (int, float)) else f"{'':9}"
        rel = f"{100 * (e['mean'] - t) / t:+8.2f}%" if isinstance(t, (int, float)) and t else ""
        lo, hi = e["ci95"]
        lines.append(f"  {label:<17}{e['mean'] * f:11.5g} ± {e['sd'] * f:<8.3g}[{lo * f:.5g}, {hi * f:.5g}]".ljust(63)
                     + truth + rel)
    for w in rep["warnings"]:
        lines.append(f"  warning: {w}")
    return "\n".join(lines)
