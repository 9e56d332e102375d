"""The baseline: a scipy least_squares point fit of the same model on the same samples (no
covariance), as the public reference implementation fits its parameters."""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from fgtip.graph import residuals as res
from fgtip.graph.problem import ObjectProblem

NAMES = ("m", "x_c", "z_c", "mu_t", "b", "dx", "dz", "kx", "kz", "kt", "radius")


def point_fit(prob: ObjectProblem, x0: np.ndarray) -> np.ndarray:
    """One near-edge trial with a push and an x_c prior; parameters in NAMES order."""
    (p,) = prob.trials
    s = prob.settings
    sl, g = prob.slip, prob.gravity
    st, sa = prob.sigma_tau[p.index], prob.sigma_arc[p.index]
    xp = prob.priors.x_c
    drift_sd = np.array([s.drift_prior_force_N_per_s, s.drift_prior_force_N_per_s, s.drift_prior_torque_Nm_per_s])

    def fun(x):
        m, x_c, z_c, mu, b, dx, dz, kx, kz, kt, R = x
        d, k = np.array([dx, dz]), np.array([kx, kz, kt])
        parts = [res.tip_torque(p.block, m, x_c, z_c, 0.0, b, d, k)[0] / st,
                 res.arc(p.arc_points, d, R)[0] / sa,
                 res.slip(sl.f_t, sl.f_down, g, mu, m)[0] / sl.f_t_sd,
                 [(x_c - xp.mean) / xp.sd], d / p.pivot_sd, k / drift_sd, [b / s.hysteresis_prior_sd_Nm]]
        parts += [res.drift_window(w.dt_tare, w.mean, k)[0] / w.sd_of_mean for w in p.bias_windows]
        return np.concatenate([np.atleast_1d(np.asarray(q, float)) for q in parts])

    return least_squares(fun, x0, x_scale="jac").x


def initial_vector(prob: ObjectProblem) -> np.ndarray:
    v = prob.initial_values()
    (p,) = prob.trials
    x = prob.point(v, p)
    return np.r_[x["m"], x["x_c"], x["z_c"], x["mu_t"], x.get("b", 0.0), x["delta"], x["drift"], x["radius"]]
