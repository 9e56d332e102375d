"""The 95 % interval of a Gaussian plus uniform errors (a declared range taken at its middle)."""
import math

import numpy as np
import pytest

from fgtip.graph.interval import Z95, coverage, half_width
from fgtip.graph.posterior import Posterior

pytestmark = pytest.mark.unit


def test_without_uniform_terms_it_is_the_gaussian_interval():
    assert math.isclose(half_width(0.3), Z95 * 0.3, rel_tol=1e-12)


def test_a_pure_uniform_covers_95_percent_of_its_half_range():
    a = 2.0
    assert math.isclose(half_width(a / math.sqrt(3), [a]), 0.95 * a, rel_tol=1e-9)


def test_the_half_width_is_the_sampled_errors_95_percent_quantile():
    rng = np.random.default_rng(0)
    n = 400_000
    for s, a in ((0.3, [1.0]), (0.5, [1.0, 0.6]), (0.2, [1.0, 1.0, 0.5])):
        e = rng.normal(0, s, n) + sum(v * rng.uniform(-1, 1, n) for v in a)
        sd = math.sqrt(s * s + sum(v * v for v in a) / 3)
        h = half_width(sd, a)
        assert abs(np.mean(np.abs(e) <= h) - 0.95) < 3 * math.sqrt(0.05 * 0.95 / n), (s, a)
        assert h < Z95 * sd  # shorter tails than a Gaussian of the same SD


def test_coverage_rises_from_zero_to_one():
    c = [coverage(h, 1.0, [1.2]) for h in np.linspace(0, 6, 13)]
    assert c[0] == 0.0 and np.all(np.diff(c) > 0) and c[-1] > 0.999999


def test_a_posterior_with_a_uniform_row_keeps_its_sd_and_narrows_its_interval():
    """m's error: Gaussian 0.01 plus 0.05 u; z_c: Gaussian only; theta* mixes both."""
    v = np.array([[0.05, 0.0, 0.0]])
    cov = np.diag([0.01 ** 2, 1e-6, 1e-6]) + v.T @ v / 3
    post = Posterior(names=("m", "x_c", "z_c"), mean=np.array([0.7, 0.05, 0.15]), cov=cov, identified=True,
                     x_c_source="given", uniform=v)
    m, z = post.estimate("m"), post.estimate("z_c")
    assert math.isclose(m.sd, math.sqrt(cov[0, 0]))
    lo, hi = m.ci95
    assert math.isclose(hi - m.mean, half_width(m.sd, [0.05])) and hi - m.mean < Z95 * m.sd
    assert math.isclose(z.ci95[1] - z.mean, Z95 * z.sd)
    assert math.isclose(post.estimate("m_z_c").uniform[0], 0.05 * 0.15)


def test_a_uniform_term_at_rounding_level_is_the_gaussian_interval():
    """A range whose effect is 1e-12 of the SD (an inset that does not move x_c) must not break
    the root bracket: the interval is the Gaussian one."""
    assert half_width(0.029, [8e-14]) == pytest.approx(Z95 * 0.029, rel=1e-12)
