"""GTSAM factors over the pure residuals of core.models.residuals.

One CustomFactor covers a whole block of samples with a vectorised residual and Jacobian: a
Python callback costs ~6.5 us (docs/design.md, "Estimation"), so per-sample factors would dominate the run time.
GTSAM's Robust noise model weights a factor by the norm of its whole error vector, which is not a
per-sample Huber loss; these factors apply per-sample Huber weights themselves (IRLS: weights
from the residual at the linearisation point).
"""
from __future__ import annotations

from collections.abc import Callable

import gtsam
import numpy as np

from fgtip.graph.keys import Var

ResidualFn = Callable[[dict[str, object]], tuple[np.ndarray, dict[str, np.ndarray]]]


def huber_weights(u: np.ndarray, k: float) -> np.ndarray:
    """IRLS weights of the Huber loss for whitened residuals u."""
    a = np.abs(u)
    return np.where(a <= k, 1.0, k / np.maximum(a, 1e-300))


def read(values: gtsam.Values, var: Var):
    return values.atDouble(var.key) if var.dim == 1 else values.atVector(var.key)


def block_factor(variables: list[Var], fn: ResidualFn, sigma: float | np.ndarray,
                 n: int, huber_k: float | None = None) -> gtsam.CustomFactor:
    """A factor with residual fn({name: value}) of length n, whitened by sigma (scalar or (n,))
    and optionally Huber-weighted per sample. Jacobians are returned in the order of variables."""
    sigma_arr = np.broadcast_to(np.asarray(sigma, float), (n,))
    noise = gtsam.noiseModel.Diagonal.Sigmas(np.ascontiguousarray(sigma_arr))
    names = [v.name for v in variables]

    def error(this: gtsam.CustomFactor, values: gtsam.Values, H: list[np.ndarray] | None) -> np.ndarray:
        vals = {v.name: read(values, v) for v in variables}
        r, J = fn(vals)
        if huber_k is not None:
            sw = np.sqrt(huber_weights(r / sigma_arr, huber_k))
            r = sw * r
        if H is not None:
            for i, name in enumerate(names):
                Ji = J[name]
                H[i] = Ji * sw[:, None] if huber_k is not None else Ji
        return r

    return gtsam.CustomFactor(noise, gtsam.KeyVector([v.key for v in variables]), error)


def prior_factor(var: Var, mean, sd) -> gtsam.NonlinearFactor:
    """Native Gaussian prior (no Python callback)."""
    if var.dim == 1:
        return gtsam.PriorFactorDouble(var.key, float(mean), gtsam.noiseModel.Isotropic.Sigma(1, float(sd)))
    sd = np.broadcast_to(np.asarray(sd, float), (var.dim,))
    return gtsam.PriorFactorVector(var.key, np.asarray(mean, float), gtsam.noiseModel.Diagonal.Sigmas(sd))
