"""Cramer-Rao bound of the estimation model under a known noise model (synthetic data).

The same graph as the estimator, with every factor's sigma replaced by the true noise that the
generator's noise model implies (per sample: the F/T noise carried to tau_y through the lever of
the sensor), no robust loss, linearised at the truth: inv(Fisher) is the bound on the covariance
of any unbiased estimator that sees the same samples and priors."""
from __future__ import annotations

import dataclasses
import math

import gtsam
import numpy as np

from core.models.frames import pivot_R_base_from_axis
from core.noise import NoiseModel
from fgtip.graph.covariance import joint_covariance
from fgtip.graph.keys import object_var
from fgtip.graph.problem import ObjectProblem


def true_values(prob: ObjectProblem, truth: dict, true_pivots: dict, base_values: gtsam.Values) -> gtsam.Values:
    """Object variables at the truth; per-trial pivot offset and radius from the true pivot in each
    trial's estimation frame; the rest (linear or Jacobian-free) from base_values."""
    v = gtsam.Values(base_values)
    for name in ("m", "x_c", "z_c", "mu_t", "width"):
        var = object_var(name)
        if v.exists(var.key):
            v.update(var.key, float(truth[name]))
    for p in prob.trials:
        tv = prob.trial_vars(p)
        fr_axis = p.frame_axis
        pivot_R_base = pivot_R_base_from_axis(fr_axis)
        d = pivot_R_base @ (np.asarray(true_pivots[p.index]["point"]) - p.vision_point)
        delta = np.array([d[0], d[2]])
        v.update(tv["delta"].key, delta)
        v.update(tv["radius"].key, float(np.linalg.norm(p.block.tip_q_rest - delta)))
    return v


def cramer_rao(prob: ObjectProblem, noise: NoiseModel, truth: dict, true_pivots: dict,
               base_values: gtsam.Values) -> dict[str, float]:
    """SD bound per object variable, and theta*'s by the delta method."""
    var_f, var_t = noise.quantised_force_var(), noise.quantised_torque_var()
    crb = ObjectProblem(prob.settings, prob.gravity, prob.priors, prob.slip)
    crb.huber = False
    for p in prob.trials:
        crb.add_trial(p)
        lever2 = (p.block.sensor_q ** 2).sum(axis=1)
        crb.sigma_tau[p.index] = np.sqrt(var_t + var_f * lever2)
        crb.sigma_arc[p.index] = max(noise.pose_sd, 1e-7)
    if prob.slip is not None:
        crb.slip = dataclasses.replace(prob.slip, f_t_sd=math.sqrt(var_f / prob.slip.n_plateau))
    values = true_values(crb, truth, true_pivots, base_values)
    G = crb.graph()
    ov = crb.object_vars()
    cov = joint_covariance(G.linearize(values), crb.all_vars())["__all__"][:len(ov), :len(ov)]
    sd = {v.name: float(math.sqrt(cov[i, i])) for i, v in enumerate(ov)}
    ix, iz = [i for i, v in enumerate(ov) if v.name == "x_c"][0], [i for i, v in enumerate(ov) if v.name == "z_c"][0]
    x, z = truth["x_c"], truth["z_c"]
    g = np.zeros(len(ov))
    g[ix], g[iz] = z / (x * x + z * z), -x / (x * x + z * z)
    sd["theta_star"] = float(math.sqrt(g @ cov @ g))
    return sd
