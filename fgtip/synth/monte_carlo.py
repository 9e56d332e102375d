"""Seeded Monte Carlo of the estimator on synthetic trials: coverage of the 95 % intervals and
the empirical SD against the Cramer-Rao bound."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.noise import NoiseModel
from fgtip.crb import cramer_rao
from fgtip.estimator import resolve_priors
from fgtip.graph.problem import ObjectProblem
from fgtip.preprocess.push import prepare_push
from fgtip.preprocess.tip import prepare_trial
from fgtip.settings import EstimatorSettings
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.generator import TrialSpec
from fgtip.synth.objects import SynthObject

PARAMS = ("m", "z_c", "x_c", "mu_t", "theta_star")


@dataclass(frozen=True)
class ParamStats:
    name: str
    coverage: float  # fraction of seeds whose 95 % interval holds the truth
    empirical_sd: float  # SD of the estimates over seeds
    crb_sd: float  # mean Cramer-Rao SD over seeds
    mean_reported_sd: float
    bias: float  # mean error
    max_rel_error: float


def run(obj: SynthObject, seeds: range, noise: NoiseModel = NoiseModel(), spec: TrialSpec = TrialSpec(),
        x_c_prior_sd: float = 5e-4, settings: EstimatorSettings = EstimatorSettings()) -> dict[str, ParamStats]:
    rows = {p: [] for p in PARAMS}
    for seed in seeds:
        ds = synthesize(obj, n_trials=1, seed=seed, noise=noise, spec=spec, x_c_prior_sd=x_c_prior_sd)
        ts = to_trial_set(ds)
        prob = ObjectProblem(settings, ts.meta.gravity, resolve_priors(ts, settings),
                             prepare_push(ts.push, ts.meta, settings))
        prob.add_trial(prepare_trial(ts.trials[0], settings))
        post = prob.solve()
        truth = ds.meta["ground_truth"]
        bound = cramer_rao(prob, noise, truth, ds.truth, prob.values)
        for p in PARAMS:
            e = post.estimate(p)
            rows[p].append((e.mean, e.sd, bound[p], truth[p]))
    out = {}
    for p, r in rows.items():
        a = np.array(r)
        err = a[:, 0] - a[:, 3]
        out[p] = ParamStats(p, float(np.mean(np.abs(err) <= 1.959964 * a[:, 1])), float(np.std(err, ddof=1)),
                            float(np.mean(a[:, 2])), float(np.mean(a[:, 1])), float(np.mean(err)),
                            float(np.max(np.abs(err / a[:, 3]))))
    return out


def table(stats: dict[str, ParamStats]) -> str:
    lines = [f"{'param':<11}{'coverage':>9}{'emp SD':>12}{'CRB SD':>12}{'emp/CRB':>9}{'rep SD':>12}{'bias':>12}{'max |rel|':>11}"]
    for s in stats.values():
        lines.append(f"{s.name:<11}{100 * s.coverage:>8.1f}%{s.empirical_sd:>12.4g}{s.crb_sd:>12.4g}"
                     f"{s.empirical_sd / s.crb_sd:>9.3f}{s.mean_reported_sd:>12.4g}{s.bias:>12.3g}"
                     f"{100 * s.max_rel_error:>10.3f}%")
    return "\n".join(lines)
