"""Noise scales fitted to residuals, so that covariances are honest.

A robust scale (MAD) resists outliers; the integrated autocorrelation time kappa inflates it when
the residuals are correlated (filtered data, unmodelled slow effects): for regressors that vary
slowly against the correlation time, Var(estimate) ~ kappa * sigma^2 (J^T J)^-1.
"""
from __future__ import annotations

import numpy as np


def robust_sigma(r: np.ndarray) -> float:
    r = np.asarray(r, float)
    return float(1.4826 * np.median(np.abs(r - np.median(r))))


def autocorrelation(r: np.ndarray, max_lag: int) -> np.ndarray:
    """Normalised autocorrelation rho[0..max_lag] via FFT."""
    x = np.asarray(r, float) - np.mean(r)
    n = len(x)
    f = np.fft.rfft(x, n=2 * n)
    ac = np.fft.irfft(f * np.conj(f))[: max_lag + 1]
    return ac / ac[0] if ac[0] > 0 else np.zeros(max_lag + 1)


def integrated_autocorrelation_time(r: np.ndarray, c: float = 5.0) -> float:
    """kappa = 1 + 2 sum_k rho_k with Sokal's window (smallest M with M >= c kappa(M)); >= 1."""
    n = len(r)
    if n < 20:
        return 1.0
    rho = autocorrelation(r, min(n - 1, 2000))
    kappa = 1.0
    for m in range(1, len(rho)):
        kappa += 2.0 * rho[m]
        if m >= c * kappa:
            break
    return float(max(1.0, kappa))


def segment_kappa(r: np.ndarray, segments: list[np.ndarray]) -> float:
    """Sample-weighted kappa over time-contiguous segments (pull, return) of one residual stream."""
    tot, acc = 0, 0.0
    for idx in segments:
        if len(idx) >= 20:
            acc += len(idx) * integrated_autocorrelation_time(r[idx])
            tot += len(idx)
    return acc / tot if tot else 1.0
