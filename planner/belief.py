"""What the planner believes about the object before (or between) press attempts: weighted
samples of (m, x_c, mu_t, mu_f). Mode 1 ties m and mu_t together (the slip onset measures
mu_t (m g + f_down)); vision gives the x_c prior; a failed attempt's peak force measures the
mode that failed (a table slide: mu_t (m g + F_p); a finger slip: mu_f F_p)."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planner import press_model as pm

NAMES = ("m", "x_c", "mu_t", "mu_f")


@dataclass(frozen=True)
class Belief:
    samples: np.ndarray  # shape=(N, 4): m [kg], x_c [m], mu_t, mu_f
    weights: np.ndarray  # shape=(N,), sum 1
    g: float = pm.G

    @property
    def m(self):
        return self.samples[:, 0]

    @property
    def x_c(self):
        return self.samples[:, 1]

    @property
    def mu_t(self):
        return self.samples[:, 2]

    @property
    def mu_f(self):
        return self.samples[:, 3]

    def mean(self) -> np.ndarray:
        return self.weights @ self.samples

    def sd(self) -> np.ndarray:
        return np.sqrt(self.weights @ (self.samples - self.mean()) ** 2)

    def effective_size(self) -> float:
        return float(1.0 / np.sum(self.weights ** 2))


def after_push(slip_force_N: float, slip_force_sd_N: float, x_c: tuple[float, float], m_range: tuple[float, float],
               f_down_N: float = 0.0, mu_t_range: tuple[float, float] = (0.05, 1.2),
               mu_f_range: tuple[float, float] = (0.4, 1.2), n: int = 4000, seed: int = 0, g: float = pm.G) -> Belief:
    """The belief after Mode 1: m log-uniform over m_range [kg] (vision's volume x a density
    range), mu_t from the measured slip force (mean, SD [N]) at each m, kept where it lies in
    mu_t_range; x_c ~ N(mean, sd) [m] kept > 0; mu_f uniform over mu_f_range (finger-object
    friction is not measured before Mode 2)."""
    rng = np.random.default_rng(seed)
    out = []
    while sum(len(o) for o in out) < n:
        k = 4 * n
        m = np.exp(rng.uniform(np.log(m_range[0]), np.log(m_range[1]), k))
        mu_t = rng.normal(slip_force_N, slip_force_sd_N, k) / (m * g + f_down_N)
        x = rng.normal(x_c[0], x_c[1], k)
        mu_f = rng.uniform(*mu_f_range, k)
        keep = (mu_t >= mu_t_range[0]) & (mu_t <= mu_t_range[1]) & (x > 0)
        if not keep.any():
            break
        out.append(np.column_stack([m, x, mu_t, mu_f])[keep])
    s = np.vstack(out)[:n] if out else np.zeros((0, 4))
    if len(s) == 0:
        raise ValueError(f"no mass in {m_range} kg gives a table friction in {mu_t_range} for a slip force of "
                         f"{slip_force_N:.2f} N")
    return Belief(s, np.full(len(s), 1.0 / len(s)), g)


def after_attempt(b: Belief, result: str, F_p: float, peak_N: float, h: float, a: float, force_sd_N: float,
                  seed: int = 0, jitter: float = 0.003, psi: float = 0.0) -> Belief:
    """Condition on an attempt at press F_p [N] on (h, a), pulling at psi [rad] up from x_O, whose
    pull met result first at peak_N [N] (measured with SD force_sd_N): the samples that predict
    that mode first, weighted by how well they predict the force; then resampled, with a little
    relative jitter against collapse (small: Mode 1 ties mu_t m to 2 %)."""
    F_tip = pm.tip_force(b.m, b.x_c, h, a, F_p, b.g, psi)
    F_slide = pm.slide_force(b.m, b.mu_t, F_p, b.g, psi)
    F_slip = pm.finger_slip_force(b.mu_f, F_p, psi)
    predicted = {"tipped": F_tip, "table_slid": F_slide, "finger_slipped": F_slip}[result]
    first = predicted <= np.minimum(np.minimum(F_tip, F_slide), F_slip) + 1e-12
    w = b.weights * first * np.exp(-0.5 * ((predicted - peak_N) / force_sd_N) ** 2)
    if w.sum() <= 0 or not np.isfinite(w.sum()):
        raise ValueError(f"no sample of the belief explains a {result} at {peak_N:.2f} N under {F_p:.2f} N: "
                         "the belief excluded the truth")
    w /= w.sum()
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(w), len(w), p=w)
    s = b.samples[idx] * np.exp(jitter * rng.standard_normal(b.samples.shape))  # positive, relative
    return replace(b, samples=s, weights=np.full(len(s), 1.0 / len(s)))
