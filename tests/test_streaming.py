import numpy as np
import pytest

from fgtip.estimator import estimate, resolve_priors
from fgtip.preprocess.push import prepare_push
from fgtip.settings import EstimatorSettings
from fgtip.streaming import StreamingEstimator
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def streamed():
    ds = synthesize(OBJECTS["box"], seed=5, spec=FAST, prior_error=False)
    ts = to_trial_set(ds)
    st = EstimatorSettings()
    tr = ts.trials[0]
    se = StreamingEstimator(tr.meta, resolve_priors(ts, st), prepare_push(ts.push, ts.meta, st), st, push=ts.push)
    ft = np.column_stack([tr.ft.t, tr.ft.wrench])
    pose = np.column_stack([tr.pose.t, tr.pose.base_t_tip, tr.pose.base_q_tip, tr.pose.state])
    history = []
    for a in range(0, len(ft), 100):
        post = se.feed(ft[a:a + 100], pose[a:a + 100])
        history.append((ft[min(a + 99, len(ft) - 1), 0], post))
    return ds, ts, se, history


def test_posterior_appears_once_lifted_and_tightens(streamed):
    ds, ts, se, history = streamed
    pull_start = ts.trials[0].pose.t[np.argmax(ts.trials[0].pose.state == 3)]
    assert all(p is None for t, p in history if t < pull_start)
    live = [(t, p) for t, p in history if p is not None]
    assert len(live) > 20
    sds = [p.estimate("z_c").sd for _, p in live]
    assert sds[-1] < 0.5 * sds[0]  # the SD of z_c falls as the object tips


def test_streamed_posterior_agrees_with_batch(streamed):
    ds, ts, se, history = streamed
    live = se.posterior()
    batch = estimate(ts).fused
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "mu_t", "theta_star"):
        s, b = live.estimate(k), batch.estimate(k)
        assert abs(s.mean - b.mean) < 2 * s.sd, k
        assert abs(s.mean - gt[k]) < 3 * s.sd, k
        assert s.sd >= 0.9 * b.sd  # streaming lacks the post-trial bias window: never more certain


def test_what_finish_estimates_is_every_row_fed_in_order(streamed):
    """finish() is the offline estimator on the received trial; what can go wrong is the stream's
    bookkeeping: a chunk lost, doubled or out of order."""
    ds, ts, se, history = streamed
    tr, got = ts.trials[0], se.received()
    np.testing.assert_array_equal(got.ft.t, tr.ft.t)
    np.testing.assert_array_equal(got.ft.wrench, tr.ft.wrench)
    np.testing.assert_array_equal(got.pose.t, tr.pose.t)
    np.testing.assert_array_equal(got.pose.base_t_tip, tr.pose.base_t_tip)
    np.testing.assert_array_equal(got.pose.base_q_tip, tr.pose.base_q_tip)
    np.testing.assert_array_equal(got.pose.state, tr.pose.state)


def test_streaming_sd_stays_honest_under_correlated_noise():
    """Slow (correlated) force noise while tipping: the refitted noise scale carries the
    autocorrelation, so the live SD is not far below the offline one and covers the truth."""
    from core.trial.records import FtStream
    from fgtip.synth.dataset import SynthDataset
    ds = synthesize(OBJECTS["heart"], seed=7, spec=FAST, prior_error=False)
    idx, ft, pose, ov = ds.trials[0]
    rng = np.random.default_rng(0)
    e = np.zeros(len(ft.t))
    for i in range(1, len(e)):  # AR(1), correlation time 100 samples
        e[i] = 0.99 * e[i - 1] + rng.normal(0, 0.01)
    w = ft.wrench.copy()
    w[:, 0] += e * np.isin(pose.state, (3, 4))
    ds = SynthDataset(ds.meta, ((idx, FtStream(ft.t, w), pose, ov),), ds.push, ds.truth)
    ts = to_trial_set(ds)
    st = EstimatorSettings()
    tr = ts.trials[0]
    se = StreamingEstimator(tr.meta, resolve_priors(ts, st), prepare_push(ts.push, ts.meta, st), st)
    F = np.column_stack([tr.ft.t, tr.ft.wrench])
    P = np.column_stack([tr.pose.t, tr.pose.base_t_tip, tr.pose.base_q_tip, tr.pose.state])
    for a in range(0, len(F), 100):
        se.feed(F[a:a + 100], P[a:a + 100])
    live, batch = se.posterior(), estimate(ts).fused
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "theta_star"):
        s, b = live.estimate(k), batch.estimate(k)
        assert s.sd >= 0.7 * b.sd, k
        assert abs(s.mean - gt[k]) < 3 * s.sd and abs(b.mean - gt[k]) < 3 * b.sd, k


def test_finish_estimates_the_whole_trial(streamed):
    ds, ts, se, history = streamed
    fin, gt = se.finish().fused, ds.meta["ground_truth"]
    for k in ("m", "z_c", "mu_t"):
        e = fin.estimate(k)
        assert abs(e.mean - gt[k]) < 3 * e.sd, k
        assert e.sd < se.posterior().estimate(k).sd * 1.1  # the offline pipeline is at least as sure
