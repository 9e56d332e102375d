"""Joint posterior covariance from a linearised graph.

gtsam.Marginals factorises with Cholesky, which declares near-noise-free data (debug runs with
the noise off) indeterminate: the variables span [kg], [m] and [N m] and the pivot offset is
known to micrometres. The graph has few variables, so the dense information matrix in an
explicit key order, Jacobi-scaled and inverted by symmetric eigendecomposition, is cheap and
stable."""
from __future__ import annotations

import gtsam
import numpy as np

from fgtip.graph.keys import Var


def information(lin: gtsam.GaussianFactorGraph, variables: list[Var]) -> np.ndarray:
    ordering = gtsam.Ordering()
    for v in variables:
        ordering.push_back(v.key)
    Lam, _ = lin.hessian(ordering)
    return Lam


def scaled_inverse(Lam: np.ndarray, rcond: float = 1e-14) -> np.ndarray:
    d = np.sqrt(np.maximum(np.diag(Lam), 1e-300))
    S = Lam / np.outer(d, d)
    w, V = np.linalg.eigh(S)
    if w.min() <= rcond * w.max():
        raise np.linalg.LinAlgError("posterior information is singular: a variable is not observed")
    return (V / w) @ V.T / np.outer(d, d)


def joint_covariance(lin: gtsam.GaussianFactorGraph, variables: list[Var]) -> dict[str, np.ndarray]:
    """{label: covariance block} for each variable plus the full matrix under '__all__'."""
    cov = scaled_inverse(information(lin, variables))
    out, i = {"__all__": cov}, 0
    for v in variables:
        out[v.label] = cov[i:i + v.dim, i:i + v.dim]
        i += v.dim
    return out
