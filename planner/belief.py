"""What the planner believes about the object before (or between) press attempts: weighted
samples of (m, x_c, mu_t, mu_f). Mode 1 ties m and mu_t together (the slip onset measures
mu_t (m g + f_down)); vision gives the x_c prior; a failed attempt's peak force measures the
mode that failed (a table slide: mu_t (m g + F_p); a finger slip: mu_f F_p; a pull at its limit:
that nothing gave way below it).

A measured force is a tight likelihood on a broad prior: reweighting alone leaves a few dozen
distinct samples. After each attempt the samples are resampled and then moved by Metropolis-
Hastings steps on the exact posterior (the Mode 1 prior's density times every attempt's
likelihood), so they stay many and spread as the posterior is."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from core.outcomes import Outcome
from planner import press_model as pm

RESULTS = (Outcome.TIPPED, Outcome.TABLE_SLID, Outcome.FINGER_SLIPPED, Outcome.PULL_LIMITED)  # what an attempt can teach


@dataclass(frozen=True)
class Mode1Prior:
    """The density the samples after Mode 1 are drawn from (up to a constant): m log-uniform
    over m_range [kg]; the slip force mu_t (m g + f_down) ~ N(slip, slip_sd) [N], with mu_t in
    mu_t_range; x_c ~ N(mean, sd) [m], > 0; mu_f uniform over mu_f_range."""

    slip_N: float
    slip_sd_N: float
    x_c: tuple[float, float]
    m_range: tuple[float, float]
    f_down_N: float = 0.0
    mu_t_range: tuple[float, float] = (0.05, 1.2)
    mu_f_range: tuple[float, float] = (0.4, 1.2)
    g: float = pm.G
    # a push that stopped without a slip: slip_N bounds mu_t (m g + f_down) from below, and
    # mu_t is uniform over mu_t_range above that bound
    slip_is_lower_bound: bool = False

    def log_density(self, s: np.ndarray) -> np.ndarray:
        """log p(m, x_c, mu_t, mu_f) per sample (-inf outside the ranges). s shape=(N, 4)."""
        m, x_c, mu_t, mu_f = s.T
        inside = ((m >= self.m_range[0]) & (m <= self.m_range[1]) & (x_c > 0)
                  & (mu_t >= self.mu_t_range[0]) & (mu_t <= self.mu_t_range[1])
                  & (mu_f >= self.mu_f_range[0]) & (mu_f <= self.mu_f_range[1]))
        normal_load = m * self.g + self.f_down_N
        if self.slip_is_lower_bound:
            inside &= mu_t * normal_load >= self.slip_N
            with np.errstate(divide="ignore", invalid="ignore"):
                lp = -np.log(m) - 0.5 * ((x_c - self.x_c[0]) / self.x_c[1]) ** 2
            return np.where(inside, lp, -np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            lp = (-np.log(m) - 0.5 * ((mu_t * normal_load - self.slip_N) / self.slip_sd_N) ** 2
                  + np.log(normal_load)  # from the slip force to mu_t at fixed m
                  - 0.5 * ((x_c - self.x_c[0]) / self.x_c[1]) ** 2)
        return np.where(inside, lp, -np.inf)


@dataclass(frozen=True)
class Attempt:
    """A press-and-pull attempt: press F_p [N] on (h, a) [m], pull tilted psi [rad]; what its
    pull met first and the pull force there [N], measured with force_sd_N."""

    result: str
    F_p: float
    peak_N: float
    h: float
    a: float
    force_sd_N: float
    psi: float = 0.0
    pull_max_N: float = math.inf

    def log_likelihood(self, s: np.ndarray, g: float) -> np.ndarray:
        """log p(this outcome | sample) (-inf where the sample predicts another mode first)."""
        m, x_c, mu_t, mu_f = s.T
        forces = {"tipped": pm.tip_force(m, x_c, self.h, self.a, self.F_p, g, self.psi),
                  "table_slid": pm.slide_force(m, mu_t, self.F_p, g, self.psi),
                  "finger_slipped": pm.finger_slip_force(mu_f, self.F_p, self.psi)}
        first = np.minimum(np.minimum(forces["tipped"], forces["table_slid"]), forces["finger_slipped"])
        if self.result == Outcome.PULL_LIMITED:  # nothing gave way below the limit
            return np.where(first >= self.pull_max_N, 0.0, -np.inf)
        predicted = forces[self.result]
        ll = -0.5 * ((predicted - self.peak_N) / self.force_sd_N) ** 2
        return np.where(predicted <= first + 1e-12, ll, -np.inf)


@dataclass(frozen=True)
class Belief:
    samples: np.ndarray  # shape=(N, 4): m [kg], x_c [m], mu_t, mu_f
    weights: np.ndarray  # shape=(N,), sum 1
    g: float = pm.G
    prior: Mode1Prior | None = None  # the density the posterior moves need; None: reweight only
    attempts: tuple[Attempt, ...] = field(default_factory=tuple)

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

    def log_posterior(self, s: np.ndarray) -> np.ndarray:
        lp = self.prior.log_density(s)
        for t in self.attempts:
            lp = lp + t.log_likelihood(s, self.g)
        return lp


def after_push(slip_force_N: float, slip_force_sd_N: float, x_c: tuple[float, float], m_range: tuple[float, float],
               f_down_N: float = 0.0, mu_t_range: tuple[float, float] = (0.05, 1.2),
               mu_f_range: tuple[float, float] = (0.4, 1.2), n: int = 4000, seed: int = 0, g: float = pm.G,
               lower_bound: bool = False) -> Belief:
    """The belief after Mode 1, drawn from Mode1Prior (see there). lower_bound: the push stopped
    at slip_force_N without a slip (slip_force_sd_N is then unused)."""
    prior = Mode1Prior(slip_force_N, slip_force_sd_N, x_c, m_range, f_down_N, mu_t_range, mu_f_range, g, lower_bound)
    rng = np.random.default_rng(seed)
    out, drawn = [], 0
    while sum(len(o) for o in out) < n and drawn < 400 * n:
        k = 4 * n
        drawn += k
        m = np.exp(rng.uniform(np.log(m_range[0]), np.log(m_range[1]), k))
        if lower_bound:
            mu_t = rng.uniform(*mu_t_range, k)
            above = mu_t * (m * g + f_down_N) >= slip_force_N
        else:
            mu_t = rng.normal(slip_force_N, slip_force_sd_N, k) / (m * g + f_down_N)
            above = True
        x = rng.normal(x_c[0], x_c[1], k)
        mu_f = rng.uniform(*mu_f_range, k)
        keep = (mu_t >= mu_t_range[0]) & (mu_t <= mu_t_range[1]) & (x > 0) & above
        out.append(np.column_stack([m, x, mu_t, mu_f])[keep])
    s = np.vstack(out)[:n] if out else np.zeros((0, 4))
    if len(s) < n // 4:
        raise ValueError(f"no mass in {m_range} kg gives a table friction in {mu_t_range} for a slip force of "
                         f"{slip_force_N:.2f} N")
    return Belief(s, np.full(len(s), 1.0 / len(s)), g, prior)


def after_attempt(b: Belief, result: str, F_p: float, peak_N: float, h: float, a: float, force_sd_N: float,
                  seed: int = 0, psi: float = 0.0, pull_max_N: float = math.inf, moves: int = 20) -> Belief:
    """Condition on an attempt (see Attempt): reweight by its likelihood, resample, then move
    each sample by `moves` Metropolis-Hastings steps on the whole posterior (random walk in the
    logs, scaled by the samples' spread). ValueError if no sample explains the outcome."""
    if result not in RESULTS:
        raise ValueError(f"result must be one of {', '.join(RESULTS)}, not {result!r}")
    if not force_sd_N > 0:
        raise ValueError(f"force_sd_N must be positive, not {force_sd_N}")
    t = Attempt(result, F_p, peak_N, h, a, force_sd_N, psi, pull_max_N)
    ll = t.log_likelihood(b.samples, b.g)
    if not np.isfinite(ll).any():
        raise ValueError(f"no sample of the belief explains a {result} at {peak_N:.2f} N under {F_p:.2f} N: "
                         "the belief excluded the truth")
    w = b.weights * np.exp(ll - ll[np.isfinite(ll)].max())
    w /= w.sum()
    rng = np.random.default_rng(seed)
    s = b.samples[rng.choice(len(w), len(w), p=w)]
    out = replace(b, samples=s, weights=np.full(len(s), 1.0 / len(s)), attempts=b.attempts + (t,))
    if b.prior is None or moves == 0:
        return out
    return replace(out, samples=_moved(out, s, moves, rng))


def _moved(b: Belief, s: np.ndarray, moves: int, rng: np.random.Generator) -> np.ndarray:
    """Metropolis-Hastings on log b.log_posterior in y = log(sample) (a Jacobian of sum y)."""
    y = np.log(s)
    scale = 2.38 / math.sqrt(y.shape[1]) * 0.5
    cov = np.cov(y.T) + np.diag(np.full(y.shape[1], 1e-8))
    L = np.linalg.cholesky(cov) * scale
    lp = b.log_posterior(s) + y.sum(axis=1)
    for _ in range(moves):
        y_new = y + rng.standard_normal(y.shape) @ L.T
        s_new = np.exp(y_new)
        lp_new = b.log_posterior(s_new) + y_new.sum(axis=1)
        with np.errstate(invalid="ignore"):
            accept = np.log(rng.uniform(size=len(y))) < lp_new - lp
        y[accept], lp[accept] = y_new[accept], lp_new[accept]
    return np.exp(y)
