"""The posterior predictive check of each trial (fgtip.graph.predictive, run by the estimator):
data the model explains passes, a trial made inconsistent with the others fails and is named."""
from __future__ import annotations

import numpy as np
import pytest

from fgtip.estimator import estimate
from fgtip.graph.predictive import check_trial, draw
from fgtip.report import build_report
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST, offset_contact_moment

pytestmark = pytest.mark.unit


def _box(n_trials: int):
    ds = synthesize(OBJECTS["box"], n_trials=n_trials, seed=0, spec=FAST, edges=("near", "far"), x_c_prior_sd=None,
                    width_sd=5e-4)
    return to_trial_set(ds)


@pytest.fixture(scope="module")
def six():
    ts = _box(6)
    return ts, estimate(ts)


def test_every_consistent_trial_passes_leave_one_out(six):
    _, res = six
    assert sorted(res.predictive) == [1, 2, 3, 4, 5, 6]
    for c in res.predictive.values():
        assert c.basis == "leave_one_out" and c.passed and c.inside_95 >= 0.9, c.as_dict()
        assert 0.5 < c.median_abs_z < 0.85  # a Gaussian's |z| has median 0.674
        assert abs(c.slip_z) < 2
    assert not [w for w in res.warnings if "predictive" in w]


def test_a_moment_offset_in_contact_on_one_trial_fails_it_and_only_it(six):
    ts, res = six
    e = res.fused.estimates()
    delta = 0.1 * e["m"].mean * ts.meta.gravity * e["x_c"].mean  # 10 % of m g x_c
    bad = estimate(offset_contact_moment(ts, 3, delta))
    assert not bad.predictive[3].passed and bad.predictive[3].inside_95 < 0.6
    assert all(c.passed for i, c in bad.predictive.items() if i != 3)
    warn = [w for w in bad.warnings if "predictive" in w]
    assert len(warn) == 1 and warn[0].startswith("trial 03: fails the posterior predictive check")
    rep = build_report(bad, ts)
    t3 = next(t for t in rep["trials"] if t["index"] == 3)
    assert t3["predictive"]["passed"] is False and t3["predictive"]["basis"] == "leave_one_out"
    assert set(t3["predictive"]) == {"basis", "inside_95", "max_z", "median_abs_z", "slip_z", "passed"}


def test_with_one_trial_per_edge_the_check_is_in_sample_and_an_offset_is_absorbed():
    """What the basis means: a trial alone over its edge predicts itself, and a constant offset in
    contact reads as another m x_c - only other trials over the edge can see it."""
    ts = _box(2)
    res = estimate(ts)
    assert {c.basis for c in res.predictive.values()} == {"in_sample"}
    assert all(c.passed for c in res.predictive.values())
    e = res.fused.estimates()
    bad = estimate(offset_contact_moment(ts, 1, 0.1 * e["m"].mean * ts.meta.gravity * e["x_c"].mean))
    assert bad.predictive[1].passed


def test_a_posterior_that_is_off_fails_the_check(six):
    """check_trial against a posterior whose m is 20 % high (its SD kept; 20 % of m g x_c is ~5 of the
    synthetic trial's sample noise): the curve is outside the band."""
    ts, res = six
    post = res.fused
    shifted = type(post)(**{**post.__dict__, "mean": post.mean * np.where(np.array(post.names) == "m", 1.2, 1.0)})
    p = res.prepared[1]
    good = check_trial(1, p.block, post.nuisance[1], post.noise[1]["sigma_tau_Nm"], post, "in_sample")
    off = check_trial(1, p.block, post.nuisance[1], post.noise[1]["sigma_tau_Nm"], shifted, "in_sample")
    assert good.passed and not off.passed and off.inside_95 < 0.5
    assert off.band.shape == (len(off.theta), 3) and np.all(off.band[:, 0] < off.band[:, 2])


def test_draws_follow_the_posterior(six):
    _, res = six
    d = draw(res.fused, 4000, np.random.default_rng(1))
    x = np.column_stack([d[n] for n in res.fused.names])
    assert np.allclose(x.mean(axis=0), res.fused.mean, atol=4 * np.sqrt(np.diag(res.fused.cov) / 4000))
    sd = np.sqrt(np.diag(res.fused.cov))
    assert np.allclose(x.std(axis=0), sd, rtol=0.06)

