"""Estimator benchmark: full posterior vs a scipy point fit on one 30 s trial, and the streaming
update latency per 100-sample chunk."""
from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np

from fgtip.bench.scipy_baseline import initial_vector, point_fit
from fgtip.estimator import resolve_priors
from fgtip.graph.problem import ObjectProblem
from fgtip.preprocess.push import prepare_push
from fgtip.preprocess.tip import prepare_trial
from fgtip.settings import EstimatorSettings
from fgtip.streaming import StreamingEstimator
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.generator import TrialSpec, stop_angle
from fgtip.synth.objects import OBJECTS


def spec_for_duration(obj, duration_s: float) -> TrialSpec:
    """Arc speed that makes the whole trial last duration_s."""
    base = TrialSpec()
    fixed = 0.5 + 0.5 + 1.0 + 0.4 + 0.3 + 0.3 + 1.2
    t_arc = (duration_s - fixed) / 2
    theta = stop_angle(obj.x_c, obj.z_c, base.eta)
    radius = math.hypot(base.press_a, obj.top_height + base.fingertip_radius)
    return dataclasses.replace(base, speed=theta / t_arc * radius)


def run(repeats: int = 7, duration_s: float = 30.0, seed: int = 0) -> dict:
    obj = OBJECTS["box"]
    settings = EstimatorSettings()
    ds = synthesize(obj, 1, seed, spec=spec_for_duration(obj, duration_s))
    ts = to_trial_set(ds)
    tr = ts.trials[0]
    slip = prepare_push(ts.push, ts.meta, settings)
    p = prepare_trial(tr, settings)
    priors = resolve_priors(ts, settings)
    post_t, fit_t, fit_a, prep_t = [], [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        prepare_trial(tr, settings)
        prep_t.append(time.perf_counter() - t0)
        prob = ObjectProblem(settings, ts.meta.gravity, priors, slip)
        prob.add_trial(p)
        t0 = time.perf_counter()
        post = prob.solve()
        post_t.append(time.perf_counter() - t0)
        base = ObjectProblem(settings, ts.meta.gravity, priors, slip)
        base.add_trial(p)
        t0 = time.perf_counter()
        x = point_fit(base, initial_vector(base))
        fit_t.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        xa = point_fit(base, initial_vector(base), analytic_jacobian=True)
        fit_a.append(time.perf_counter() - t0)
    lat = stream_latency(ts, settings, priors, slip)
    post_s, fit_s = statistics.median(post_t), statistics.median(fit_t)
    return {"posterior_s": post_s, "scipy_point_fit_s": fit_s, "ratio": post_s / fit_s,
            "scipy_point_fit_analytic_jac_s": statistics.median(fit_a),
            "stream_chunk_ms": float(np.median(lat)), "stream_chunk_p95_ms": float(np.percentile(lat, 95)),
            "preprocess_s": statistics.median(prep_t), "samples": int(len(tr.ft.t)),
            "lifted_samples": len(p.block), "repeats": repeats,
            "agreement": {"m": [post.estimate("m").mean, float(x[0]), float(xa[0])],
                          "z_c": [post.estimate("z_c").mean, float(x[2]), float(xa[2])]}}


def stream_latency(ts, settings, priors, slip) -> np.ndarray:
    tr = ts.trials[0]
    se = StreamingEstimator(tr.meta, priors, slip, settings)
    ft = np.column_stack([tr.ft.t, tr.ft.wrench])
    pose = np.column_stack([tr.pose.t, tr.pose.base_t_tip, tr.pose.base_q_tip, tr.pose.state])
    lat = []
    for a in range(0, len(ft), 100):
        t0 = time.perf_counter()
        se.feed(ft[a:a + 100], pose[a:a + 100])
        lat.append(time.perf_counter() - t0)
    return np.array(lat) * 1e3


def report(r: dict) -> str:
    return "\n".join([
        f"estimator benchmark: one trial, {r['samples']} samples ({r['lifted_samples']} lifted), median of {r['repeats']}",
        f"  posterior (GTSAM, covariances, noise refit)  {1e3 * r['posterior_s']:8.1f} ms",
        f"  scipy least_squares point fit, same model    {1e3 * r['scipy_point_fit_s']:8.1f} ms",
        f"  ratio posterior / point fit                  {r['ratio']:8.2f}   (goal <= 1.0)",
        f"  (the point fit given analytic Jacobians       {1e3 * r['scipy_point_fit_analytic_jac_s']:8.1f} ms: "
        f"ratio {r['posterior_s'] / r['scipy_point_fit_analytic_jac_s']:.2f})",
        f"  preprocessing (shared by both, not in either) {1e3 * r['preprocess_s']:7.1f} ms",
        f"  streaming update per 100-sample chunk        {r['stream_chunk_ms']:8.2f} ms median, "
        f"{r['stream_chunk_p95_ms']:.2f} ms p95   (goal <= 10 ms)",
        "  m: posterior {:.5f}, point fits {:.5f} / {:.5f};  z_c: {:.5f}, {:.5f} / {:.5f}".format(
            *r["agreement"]["m"], *r["agreement"]["z_c"]),
    ])
