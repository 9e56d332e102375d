"""A fixed tipping edge set in from the side faces vision sees (EstimatorSettings.edge_inset_range_m):
the object pivots at its bottom face's edge, in by f, without rolling. Synthetic trials of the
object between its two edges (width W - 2f, CoM x_c - f from the near one) with vision's width
the faces' W, so the levers the estimator is told are the faces'."""
import dataclasses

import pytest

from core.trial.records import Gaussian1
from fgtip.estimator import estimate
from fgtip.settings import EstimatorSettings
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST

pytestmark = pytest.mark.unit

INSET = 1.5e-3  # [m] a moulded base's foot, or a fillet the body stands on the flat of
FACE = OBJECTS["box"]  # as vision sees it: W 0.100 m, x_c 0.050 m from the near face


@pytest.fixture(scope="module")
def trials():
    between = dataclasses.replace(FACE, width=FACE.width - 2 * INSET, x_c=FACE.x_c - INSET)
    ds = synthesize(between, n_trials=2, seed=3, spec=FAST, edges=("near", "far"), x_c_prior_sd=None,
                    width_sd=5e-4, prior_error=False)
    ts = to_trial_set(ds)
    return dataclasses.replace(ts, meta=dataclasses.replace(ts.meta, width=Gaussian1(FACE.width, 5e-4)))


def m_error(res):
    return res.fused.estimate("m").mean / FACE.m - 1


def test_a_pivot_set_in_from_the_faces_reads_m_low_by_twice_the_inset_over_the_width(trials):
    assert m_error(estimate(trials, EstimatorSettings())) == pytest.approx(-2 * INSET / FACE.width, abs=0.003)


def test_the_inset_given_recovers_m_and_x_c_from_the_face(trials):
    r = estimate(trials, EstimatorSettings(edge_inset_range_m=(INSET, INSET)))
    assert abs(m_error(r)) < 0.003
    assert r.fused.estimate("x_c").mean == pytest.approx(FACE.x_c, abs=3e-4)


def test_an_inset_range_widens_m_s_interval_over_what_its_middle_costs(trials):
    exact = estimate(trials, EstimatorSettings(edge_inset_range_m=(INSET, INSET))).fused.estimate("m")
    ranged = estimate(trials, EstimatorSettings(edge_inset_range_m=(0.0, 2 * INSET + 2e-3))).fused.estimate("m")
    assert abs(ranged.mean - FACE.m) > 2 * exact.sd  # the middle (2.5 mm) is 1 mm off ...
    assert abs(ranged.mean - FACE.m) < 2 * ranged.sd  # ... and the interval says so
