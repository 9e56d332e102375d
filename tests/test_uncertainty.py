"""Honest uncertainty: 95 % intervals cover the truth 90-99 % of the time over 200 seeded
trials, and the empirical SD is within 1.2x of the Cramer-Rao bound of the noise model."""
import pytest

from fgtip.synth import monte_carlo
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST

pytestmark = pytest.mark.unit

SEEDS = range(200)


# the heart (x_c known to 0.05 mm) in the full run only: the same check on a second object
@pytest.mark.parametrize("obj,x_c_sd", [("box", 5e-4), pytest.param("heart", 5e-5, marks=pytest.mark.slow)])
def test_coverage_and_cramer_rao(obj, x_c_sd):
    stats = monte_carlo.run(OBJECTS[obj], SEEDS, spec=FAST, x_c_prior_sd=x_c_sd)
    print("\n" + monte_carlo.table(stats))
    for s in stats.values():
        assert 0.90 <= s.coverage <= 0.99, s
        assert s.empirical_sd <= 1.2 * s.crb_sd, s
        # and the bound is a real bound: the spread is not far below it either
        assert s.empirical_sd >= 0.8 * s.crb_sd, s
        assert s.mean_reported_sd == pytest.approx(s.crb_sd, rel=0.15), s
