"""Fusing trials with a random-effects model: each trial's amplitudes phi_i = (A_i, B_i) =
(m g x_arm, m g z_c) [N m] scatter about the object's with a between-trial covariance T that the
trials themselves estimate, on top of their own (noise + discrepancy) covariance V_i.

- T by the method of moments: the trials' sample covariance less their mean V_i, clipped to
  positive semi-definite;
- the pooled phi by weights (V_i + T)^-1, its covariance (sum of weights)^-1, scaled by
  max(1, q (t_{2(k-1),0.975} / z_0.975)^2) with q = sum r_i' W_i r_i / (2 (k - 1)) the
  Hartung-Knapp-Sidik-Jonkman factor: when the trials scatter more than their covariances say,
  the scatter sets the SD, widened so that a handful of trials gets the Student-t interval's
  width as a Gaussian SD; never narrower than the model's own;
- the systematic discrepancy (the same finger every trial) is added after pooling: it does not
  average out. Its uniform terms (a declared range, fgtip.graph.interval) stay uniform: the
  same u in every trial moves the pooled phi by (sum W_i)^-1 sum W_i d_i u;
- a trial's uniform terms that vary from trial to trial (the skid) are Gaussian once pooled
  (averaged, and in the scatter); with one trial they stay uniform.
With one trial the pooled covariance is that trial's V + systematic.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import special

from fgtip.graph.discrepancy import Discrepancy
from fgtip.graph.interval import Z95


@dataclass(frozen=True)
class TrialSummary:
    """What one trial observes, with the nuisances (pivot, bias, hysteresis) marginalised."""

    index: int
    far_edge: bool
    phi: np.ndarray  # shape=(2,) (A, B) [N m]
    cov: np.ndarray  # shape=(2, 2) from the trial's own posterior (noise) [N m]^2
    discrepancy: Discrepancy

    @property
    def total_cov(self) -> np.ndarray:
        return self.cov + self.discrepancy.random + self.discrepancy.systematic


@dataclass(frozen=True)
class Pooled:
    far_edge: bool
    phi: np.ndarray  # shape=(2,)
    cov: np.ndarray  # shape=(2, 2), systematic part included
    between: np.ndarray  # shape=(2, 2) T: the trials' scatter beyond their own covariances
    k: int  # trials
    hksj: float  # q: the trials' scatter over what their covariances say (1 for one trial)
    scale: float  # applied to the pooled covariance: max(1, q (t_{2(k-1)} / z)^2)
    uniform: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # rows d [N m]: error d u,
    # u ~ U(-1, 1), already in cov


def _psd(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return (V * np.maximum(w, 0.0)) @ V.T


def pool(trials: list[TrialSummary]) -> Pooled:
    """Pool trials over one edge (near or far)."""
    k = len(trials)
    V = np.array([t.cov + t.discrepancy.random for t in trials])
    phi = np.array([t.phi for t in trials])
    if k == 1:
        dc = trials[0].discrepancy
        return Pooled(trials[0].far_edge, phi[0], V[0] + dc.systematic, np.zeros((2, 2)), 1, 1.0, 1.0,
                      np.vstack([dc.uniform_random, dc.uniform_systematic]))
    T = _psd(np.cov(phi.T, ddof=1) - V.mean(axis=0))
    W = np.array([np.linalg.inv(v + T) for v in V])
    info = W.sum(axis=0)
    cov = np.linalg.inv(info)
    mean = cov @ np.einsum("kij,kj->i", W, phi)
    d = phi - mean
    q = float(np.einsum("ki,kij,kj->", d, W, d)) / (2 * (k - 1))
    t_factor = (special.stdtrit(2 * (k - 1), 0.975) / Z95) ** 2  # q has 2 (k - 1) degrees of freedom
    scale = max(1.0, q * t_factor)  # the scatter's variance with its t interval, or the model's if larger
    sys_cov, u_sys = _systematic(trials, W, cov)
    return Pooled(trials[0].far_edge, mean, cov * scale + sys_cov, T, k, q, scale, u_sys)


def _systematic(trials: list[TrialSummary], W: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The systematic covariance of the pooled phi and its uniform rows: what is not uniform
    averaged over the trials; each uniform term with the same u in every trial, weighted."""
    D = [t.discrepancy.uniform_systematic for t in trials]
    rest = np.mean([t.discrepancy.systematic - d.T @ d / 3.0 for t, d in zip(trials, D)], axis=0)
    if len({d.shape for d in D}) != 1:  # trials declaring different ranges: no common u
        return np.mean([t.discrepancy.systematic for t in trials], axis=0), np.zeros((0, 2))
    u = np.einsum("ij,kjl,knl->ni", cov, W, np.array(D)) if D[0].size else np.zeros((0, 2))
    return rest + u.T @ u / 3.0, u


def outliers(trials: list[TrialSummary], k_sd: float) -> list[tuple[int, str, float]]:
    """Trials whose theta* or B = m g z_c differ from the others' pooled estimate (leave one
    out) by more than k_sd combined SDs: (trial index, name, z)."""
    out = []
    if len(trials) < 3:
        return out
    for i, t in enumerate(trials):
        rest = pool(trials[:i] + trials[i + 1:])
        C = t.cov + t.discrepancy.random + rest.cov
        A, B = t.phi
        gA, gB = rest.phi
        g = np.array([B, -A]) / (A * A + B * B)  # d atan2(A, B)
        z_theta = (np.arctan2(A, B) - np.arctan2(gA, gB)) / np.sqrt(g @ C @ g)
        z_B = (B - gB) / np.sqrt(C[1, 1])
        for name, z in (("theta_star", z_theta), ("m_g_z_c", z_B)):
            if abs(z) > k_sd:
                out.append((t.index, name, float(z)))
    return out
