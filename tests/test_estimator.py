import dataclasses
import math

import numpy as np
import pytest

from fgtip.estimator import estimate
from fgtip.report import build_report
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.noise import NoiseModel
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST

# Objects over the range (0.15-5 kg, z_c 0.08-0.25 m, mu_t 0.1-0.7) at yawed poses.
RECOVERY = [("box", 0.0), ("heart", 0.5), ("flashlight", -0.4), ("monitor", 0.3),
            ("light_low", -0.25), ("mid_tall", 0.45), ("heavy_grippy", -0.5)]


def run(obj, seed=0, **kw):
    spec = kw.pop("spec", FAST)
    ds = synthesize(OBJECTS[obj], seed=seed, spec=spec, **kw)
    return ds, estimate(to_trial_set(ds))


@pytest.mark.parametrize("obj,yaw", RECOVERY)
def test_truth_recovery_within_one_percent(obj, yaw):
    """Default noise; x_c known to 0.5 mm (prior SD 0.5 mm, centred on the truth)."""
    spec = dataclasses.replace(FAST, yaw=yaw, near_edge_point=(0.42 + 0.05 * math.cos(yaw), 0.1 * yaw, 0.0))
    ds, res = run(obj, seed=11, spec=spec, prior_error=False)
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "mu_t"):
        e = res.fused.estimate(k)
        assert abs(e.mean - gt[k]) / gt[k] <= 0.01, (k, e.mean, gt[k])
    # the pivot axis was yawed, and the estimate's pivot is on the true edge
    assert abs(np.degrees(np.arccos(abs(res.prepared[1].frame_axis @ ds.truth[1]["axis"])))) < 0.05


def test_noise_off_is_exact():
    ds, res = run("monitor", noise=NoiseModel.off(), prior_error=False)
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "mu_t", "theta_star"):
        assert res.fused.estimate(k).mean == pytest.approx(gt[k], rel=1e-4)


def test_doubling_the_x_c_prior_sd_doubles_m_relative_sd():
    sds = []
    for sd in (2e-3, 4e-3):
        _, res = run("box", x_c_prior_sd=sd, prior_error=False)
        e = res.fused.estimate("m")
        sds.append(e.sd / e.mean)
    assert sds[1] / sds[0] == pytest.approx(2.0, rel=0.03)


def test_one_pivot_without_x_c_prior_is_not_identified():
    ds, res = run("box", x_c_prior_sd=None)
    assert not res.fused.identified
    rep = build_report(res, to_trial_set(ds))
    for k in ("m", "z_c", "x_c", "mu_t"):
        assert rep["estimates"][k]["mean"] is None and rep["estimates"][k]["identified"] is False
    assert "not identified" in rep["identifiability"] and any("m is not identified" in w for w in rep["warnings"])
    # what is identified is still there, and right
    gt = ds.meta["ground_truth"]
    assert rep["estimates"]["theta_star"]["mean"] == pytest.approx(gt["theta_star"], abs=3 * rep["estimates"]["theta_star"]["sd"])
    A = rep["combinations"]["m_x_c"]
    assert A["mean"] == pytest.approx(gt["m"] * gt["x_c"], abs=4 * A["sd"])
    assert rep["covariance"]["names"] == ["m_x_c", "m_z_c"] and rep["x_c_source"] is None


def test_two_pivots_with_width_identify_m_without_x_c_prior():
    ds, res = run("box", n_trials=2, x_c_prior_sd=None, width_sd=5e-4, edges=("near", "far"), prior_error=False)
    post = res.fused
    assert post.identified and post.x_c_source == "two_pivots"
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "x_c", "mu_t"):
        e = post.estimate(k)
        assert abs(e.mean - gt[k]) / gt[k] < 0.01 and abs(e.mean - gt[k]) < 4 * e.sd, k


def test_missing_return_phase_gives_estimate_with_warning():
    spec = dataclasses.replace(FAST, with_return=False)
    ds, res = run("box", spec=spec, noise=NoiseModel().scaled(hysteresis_frac=0.0), prior_error=False)
    assert any("hysteresis not cancelled" in w for w in res.warnings)
    assert "b" not in res.fused.nuisance[1]
    gt = ds.meta["ground_truth"]
    assert res.fused.estimate("z_c").mean == pytest.approx(gt["z_c"], rel=0.02)


def test_hysteresis_is_cancelled_by_the_return_phase():
    ds, res = run("heart", noise=NoiseModel().scaled(hysteresis_frac=0.08), prior_error=False)
    b = res.fused.nuisance[1]["b"]
    true_b = ds.truth[1]["hysteresis_Nm"]
    assert b["mean"][0] == pytest.approx(true_b, abs=4 * b["sd"][0])
    assert res.fused.estimate("z_c").mean == pytest.approx(ds.meta["ground_truth"]["z_c"], rel=0.01)


def test_trials_fuse_and_each_has_its_own_estimate():
    ds, res = run("heart", n_trials=3, x_c_prior_sd=5e-5, prior_error=False)
    assert sorted(res.per_trial) == [1, 2, 3]
    fused_sd = res.fused.estimate("theta_star").sd
    single_sd = [p.estimate("theta_star").sd for p in res.per_trial.values()]
    assert fused_sd < min(single_sd) / 1.4  # ~1/sqrt(3)


def test_outliers_are_down_weighted():
    noisy = NoiseModel().scaled(outlier_rate=0.01, outlier_force=3.0)
    ds, res = run("box", seed=4, noise=noisy, prior_error=False)
    gt = ds.meta["ground_truth"]
    e = res.fused.estimate("theta_star")
    assert abs(e.mean - gt["theta_star"]) < 4 * e.sd
    assert res.fused.estimate("z_c").mean == pytest.approx(gt["z_c"], rel=0.01)


def test_filtered_fit_keeps_honest_sds():
    """With the paper's median + Savitzky-Golay pre-filter the residuals are correlated; the
    fitted noise scale carries the autocorrelation, so the SD stays close to the raw fit's."""
    ds = synthesize(OBJECTS["box"], seed=2, spec=FAST, prior_error=False)
    ts = to_trial_set(ds)
    from fgtip.settings import EstimatorSettings
    raw = estimate(ts).fused.estimate("theta_star")
    filt = estimate(ts, dataclasses.replace(EstimatorSettings(), filter_fit=True)).fused.estimate("theta_star")
    assert filt.sd == pytest.approx(raw.sd, rel=0.35)
    assert abs(filt.mean - raw.mean) < 2 * raw.sd
