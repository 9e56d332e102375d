"""The random-effects pooling and the amplitude factor of the object stage."""
import numpy as np
import pytest

from core.models.residuals import amplitudes
from fgtip.graph.discrepancy import Discrepancy
from fgtip.graph.random_effects import TrialSummary, pool

pytestmark = pytest.mark.unit


def summary(i, phi, cov):
    z = np.zeros((2, 2))
    return TrialSummary(i, False, np.asarray(phi, float), np.asarray(cov, float), Discrepancy(z, z, {}))


def test_one_trial_is_its_own_estimate():
    s = summary(1, [1.0, 2.0], np.diag([0.01, 0.04]))
    p = pool([s])
    assert np.allclose(p.phi, [1.0, 2.0]) and np.allclose(p.cov, s.cov) and p.k == 1


def test_consistent_trials_pool_to_the_inverse_variance_mean():
    """Trials that scatter as their covariances say: no between-trial covariance, the weighted
    mean, and the model's covariance (the t widening never makes it narrower)."""
    rng = np.random.default_rng(0)
    V = np.diag([0.01, 0.04])
    phis = [np.array([1.0, 2.0]) + rng.multivariate_normal(np.zeros(2), V) * 0.3 for _ in range(10)]
    p = pool([summary(i, ph, V) for i, ph in enumerate(phis)])
    assert np.allclose(p.between, 0.0)
    assert np.allclose(p.phi, np.mean(phis, axis=0))
    assert np.allclose(p.cov, V / 10)  # q (t/z)^2 < 1 here: the model's covariance stands


def test_trials_that_scatter_more_than_they_say_widen_the_fused_sd():
    rng = np.random.default_rng(1)
    V = np.diag([1e-4, 1e-4])  # the trials claim 1 % ...
    phis = [np.array([1.0, 2.0]) + rng.normal(0, 0.05, 2) for _ in range(10)]  # ... and scatter by 5 %
    p = pool([summary(i, ph, V) for i, ph in enumerate(phis)])
    sd = np.sqrt(np.diag(p.cov))
    scatter_se = np.std(phis, axis=0, ddof=1) / np.sqrt(10)
    assert np.all(sd >= scatter_se)  # never smaller than the scatter allows
    assert np.all(np.sqrt(np.diag(p.between)) > 0.02)  # 5 % scatter, estimated from 10 trials
    assert p.scale > 1


def test_a_systematic_discrepancy_does_not_average_out():
    z = np.zeros((2, 2))
    S = np.diag([0.04, 0.0])
    trials = [TrialSummary(i, False, np.array([1.0, 2.0]), np.diag([1e-4, 1e-4]), Discrepancy(z, S, {}))
              for i in range(10)]
    assert pool(trials).cov[0, 0] >= 0.04


def test_amplitude_jacobian_matches_finite_differences():
    phi = np.array([0.3, 0.9])
    for far in (False, True):
        x = {"m": 0.7, "x_c": 0.05, "z_c": 0.15, "width": 0.1}
        r, J = amplitudes(phi, x["m"], x["x_c"], x["z_c"], x["width"], far, 9.81)
        for k in x:
            h = 1e-7
            xp = dict(x, **{k: x[k] + h})
            rp, _ = amplitudes(phi, xp["m"], xp["x_c"], xp["z_c"], xp["width"], far, 9.81)
            assert np.allclose((rp - r) / h, J[k][:, 0], atol=1e-5), (far, k)


def _with_uniform(i, d_random, d_systematic, V=np.diag([1e-4, 1e-4])):
    ur, us = np.atleast_2d(d_random), np.atleast_2d(d_systematic)
    disc = Discrepancy(ur.T @ ur / 3, us.T @ us / 3, {}, uniform_random=ur, uniform_systematic=us)
    return TrialSummary(i, False, np.array([1.0, 2.0]), V, disc)


def test_one_trial_keeps_its_uniform_terms():
    p = pool([_with_uniform(1, [0.01, 0.02], [0.0, 0.03])])
    assert np.allclose(p.uniform, [[0.01, 0.02], [0.0, 0.03]])


def test_pooled_trials_keep_only_the_systematic_uniform_term():
    """The skid (random) averages into a Gaussian; the compliance's u is the same every trial,
    so with equal trials the pooled phi moves by the whole d u."""
    p = pool([_with_uniform(i, [0.01, 0.02], [0.0, 0.03]) for i in range(10)])
    assert np.allclose(p.uniform, [[0.0, 0.03]])
    assert p.cov[1, 1] >= 0.03 ** 2 / 3
