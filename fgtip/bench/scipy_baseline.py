"""The baseline: a scipy least_squares point fit of the same model on the same samples (no
covariance), as the public reference implementation fits its parameters."""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from core.models import residuals as res
from fgtip.graph.problem import ObjectProblem

NAMES = ("m", "x_c", "z_c", "mu_t", "b", "dx", "dz", "kx", "kz", "kt", "ox", "oz", "ot", "radius")


def point_fit(prob: ObjectProblem, x0: np.ndarray, analytic_jacobian: bool = False) -> np.ndarray:
    """One near-edge trial with a push and an x_c prior; parameters in NAMES order. By default
    scipy's finite-difference Jacobian (the reference implementation's way); analytic_jacobian
    gives it the model's own Jacobians, to show what the baseline could do at best."""
    (p,) = prob.trials
    s = prob.settings
    sl, g = prob.slip, prob.gravity
    st, sa = prob.sigma_tau[p.index], prob.sigma_arc[p.index]
    xp = prob.priors.x_c
    drift_sd = np.array([s.drift_prior_force_N_per_s, s.drift_prior_force_N_per_s, s.drift_prior_torque_Nm_per_s])
    col = {n: i for i, n in enumerate(NAMES)}
    groups = {"m": ["m"], "x_c": ["x_c"], "z_c": ["z_c"], "mu_t": ["mu_t"], "b": ["b"], "delta": ["dx", "dz"],
              "drift": ["kx", "kz", "kt"], "offset": ["ox", "oz", "ot"], "radius": ["radius"]}
    offset_sd = np.array([s.tare_offset_prior_force_N, s.tare_offset_prior_force_N, s.tare_offset_prior_torque_Nm])
    b_sd = prob.hysteresis_sd(p)

    def unpack(x):
        m, x_c, z_c, mu, b, dx, dz, kx, kz, kt, ox, oz, ot, R = x
        return m, x_c, z_c, mu, b, np.array([dx, dz]), np.array([kx, kz, kt]), np.array([ox, oz, ot]), R

    def blocks(x):
        m, x_c, z_c, mu, b, d, k, o, R = unpack(x)
        out = [(res.tip_torque(p.block, m, x_c, z_c, 0.0, b, d, k, o), st),
               (res.arc(p.arc_points, d, R), sa),
               (res.slip(sl.f_t, sl.f_down, g, mu, m), sl.f_t_sd),
               ((np.array([x_c - xp.mean]), {"x_c": np.ones((1, 1))}), xp.sd),
               ((d, {"delta": np.eye(2)}), p.pivot_sd),
               ((k, {"drift": np.eye(3)}), drift_sd),
               ((o, {"offset": np.eye(3)}), offset_sd),
               ((np.array([b]), {"b": np.ones((1, 1))}), b_sd)]
        out += [(res.drift_window(w.dt_tare, w.mean, k, o), w.sd_of_mean) for w in p.bias_windows]
        return out

    def fun(x):
        return np.concatenate([np.atleast_1d(r / sd) for (r, _), sd in blocks(x)])

    def jac(x):
        rows = []
        for (r, J), sd in blocks(x):
            M = np.zeros((len(np.atleast_1d(r)), len(NAMES)))
            for name, Jn in J.items():
                if name in groups:
                    M[:, [col[c] for c in groups[name]]] = Jn
            rows.append(M / np.reshape(sd, (-1, 1)) if np.ndim(sd) else M / sd)
        return np.vstack(rows)

    return least_squares(fun, x0, jac=jac if analytic_jacobian else "2-point", x_scale="jac").x


def initial_vector(prob: ObjectProblem) -> np.ndarray:
    v = prob.initial_values()
    (p,) = prob.trials
    x = prob.point(v, p)
    return np.r_[x["m"], x["x_c"], x["z_c"], x["mu_t"], x["b"], x["delta"], x["drift"], x["offset"], x["radius"]]
