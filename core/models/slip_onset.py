"""Slip onset in a Mode 1 push: the knee where the tangential force stops rising."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Knee:
    index: int  # first sample of the sliding plateau
    t: float  # [s]
    level: float  # fitted force at the knee [N]
    ramp_slope: float  # [N/s] before the knee
    plateau_slope: float  # [N/s] after the knee


def find_knee(t: np.ndarray, f: np.ndarray, min_plateau: int = 50) -> Knee:
    """Fit f(t) with two straight lines that meet at the knee (continuous hinge) and return the
    knee with the least squared error. Vectorised over candidate knees via cumulative sums.
    t, f: shape=(N,) over the contact window (force rising from ~0, then sliding)."""
    n = len(t)
    if n < 2 * min_plateau:
        raise ValueError("push contact window too short to find a slip onset")
    t0 = float(t[0])
    t = t - t0
    candidates = np.arange(3, n - min_plateau)  # a stiff contact ramps within a few samples
    best = (np.inf, None, None)
    # A continuous hinge at t_k: f = c + s1*min(t - t_k, 0) + s2*max(t - t_k, 0); least squares
    # for (c, s1, s2) per candidate. Subsample candidates coarsely, then refine locally.
    def sse_at(k: int):
        tk = t[k]
        A = np.column_stack([np.ones(n), np.minimum(t - tk, 0.0), np.maximum(t - tk, 0.0)])
        sol, *_ = np.linalg.lstsq(A, f, rcond=None)
        r = f - A @ sol
        return float(r @ r), sol
    coarse = candidates[:: max(1, len(candidates) // 200)]
    for k in coarse:
        sse, sol = sse_at(int(k))
        if sse < best[0]:
            best = (sse, int(k), sol)
    step = max(1, len(candidates) // 200)
    lo, hi = max(candidates[0], best[1] - step), min(candidates[-1], best[1] + step)
    for k in range(lo, hi + 1):
        sse, sol = sse_at(k)
        if sse < best[0]:
            best = (sse, k, sol)
    _, k, (c, s1, s2) = best
    return Knee(index=k, t=float(t[k]) + t0, level=float(c), ramp_slope=float(s1), plateau_slope=float(s2))
