"""The central interval of an estimate whose error is a Gaussian plus bounded uniform terms.

A cell quantity declared only as a range (the finger's skid fraction, the pad's compliance:
meta.json tool.skid_frac, tool.pad_compliance_m_per_N) is taken at its middle, and its error is
uniform over the range: e = sum_i a_i u_i, u_i ~ U(-1, 1), a_i the half-width it maps to. The
covariance carries it as a_i^2 / 3, so the SD stays the error's SD; but +-1.96 SD of a uniform
covers all of it, so where such a term dominates, +-1.96 SD is wider than a 95 % interval. The
interval here is the 95 % one of N(0, sd^2 - sum a_i^2 / 3) + sum a_i u_i.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special

Z95 = 1.959963984540054
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(32)  # over u in [-1, 1] of the other uniforms


def _cdf_gauss_uniform(x: np.ndarray, s: float, a: float) -> np.ndarray:
    """P(N(0, s^2) + a U(-1, 1) <= x): the uniform's average of the Gaussian CDF,
    (s / 2a) [psi((x + a) / s) - psi((x - a) / s)], psi(z) = z Phi(z) + phi(z)."""
    if a <= 1e-12 * max(s, 1e-300):
        return special.ndtr(x / s)
    if s <= 1e-9 * a:
        return np.clip((x + a) / (2 * a), 0.0, 1.0)

    def psi(z):
        return z * special.ndtr(z) + np.exp(-0.5 * z * z) / math.sqrt(2 * math.pi)
    return s / (2 * a) * (psi((x + a) / s) - psi((x - a) / s))


def coverage(h: float, sd: float, half_widths) -> float:
    """P(|e| <= h) for the error above (sd: its total SD)."""
    a = sorted((abs(float(v)) for v in half_widths), reverse=True)
    s = math.sqrt(max(sd * sd - sum(v * v for v in a) / 3.0, 0.0))
    if not a:
        return float(2 * special.ndtr(h / s) - 1) if s > 0 else 1.0
    if s == 0.0 and len(a) == 1:
        return min(h / a[0], 1.0)
    shifts, weights = np.zeros(1), np.ones(1)
    for v in a[1:]:  # the smaller uniforms by Gauss-Legendre: each shifts the first's CDF
        shifts = (shifts[:, None] + v * _NODES[None, :]).ravel()
        weights = (weights[:, None] * 0.5 * _WEIGHTS[None, :]).ravel()
    s_eff = max(s, 1e-9 * a[0])

    def F(x):
        return float(weights @ _cdf_gauss_uniform(x - shifts, s_eff, a[0]))

    return F(h) - F(-h)


def half_width(sd: float, half_widths=(), level: float = 0.95) -> float:
    """h with P(|e| <= h) = level; +-z sd when there is no uniform term."""
    z = float(special.ndtri(0.5 + 0.5 * level))
    a = [abs(float(v)) for v in half_widths if abs(float(v)) > 1e-9 * sd]  # below: rounding, not a range
    if not a or sd <= 0.0:
        return z * sd
    from scipy import optimize  # lazy: scipy.optimize takes 0.4 s to import, and few intervals need it
    hi = (z * sd + sum(a)) * (1 + 1e-9)  # the Gaussian's quantile plus every bound: at least level
    return float(optimize.brentq(lambda h: coverage(h, sd, a) - level, 0.0, hi, xtol=1e-12 * hi))
