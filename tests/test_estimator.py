import dataclasses
import math

import numpy as np
import pytest

from core.noise import NoiseModel
from core.trial.records import Gaussian1
from fgtip.estimator import estimate
from fgtip.report import build_report
from fgtip.settings import EstimatorSettings
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST

pytestmark = pytest.mark.unit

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


@pytest.mark.parametrize("frac", [0.02, 0.04])
def test_missing_return_phase_gives_an_honest_estimate_with_warning(frac):
    """Without the return phase the hysteresis cannot be cancelled: the estimate is still given,
    with a warning, and its interval widens to cover what b can do (prior: 5 % of the moment)."""
    noise = NoiseModel().scaled(hysteresis_frac=frac)
    ds, res = run("box", spec=dataclasses.replace(FAST, with_return=False), noise=noise, prior_error=False,
                  x_c_prior_sd=5e-5)
    _, full = run("box", noise=noise, prior_error=False, x_c_prior_sd=5e-5)
    assert any("hysteresis not cancelled" in w for w in res.warnings)
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "theta_star"):
        e = res.fused.estimate(k)
        assert abs(e.mean - gt[k]) < 1.96 * e.sd, (k, e.mean, e.sd, gt[k])
        assert e.sd > 2 * full.fused.estimate(k).sd  # the return phase is what pins b


def test_hysteresis_is_cancelled_by_the_return_phase():
    ds, res = run("heart", noise=NoiseModel().scaled(hysteresis_frac=0.08), prior_error=False)
    b = res.fused.nuisance[1]["b"]
    true_b = ds.truth[1]["hysteresis_Nm"]
    assert b["mean"][0] == pytest.approx(true_b, abs=4 * b["sd"][0])
    assert res.fused.estimate("z_c").mean == pytest.approx(ds.meta["ground_truth"]["z_c"], rel=0.01)


def test_trials_fuse_and_each_has_its_own_estimate():
    """One joint graph: three consistent trials shrink the SD by ~1/sqrt(3). Random effects: the
    fused SD is never below the trials' inverse-variance one (the scatter of three trials can
    only widen it)."""
    joint = dataclasses.replace(EstimatorSettings(), fusion="joint")
    ds = synthesize(OBJECTS["heart"], n_trials=3, seed=0, spec=FAST, x_c_prior_sd=5e-5, prior_error=False)
    for settings in (joint, EstimatorSettings()):
        res = estimate(to_trial_set(ds), settings)
        assert sorted(res.per_trial) == [1, 2, 3]
        fused_sd = res.fused.estimate("theta_star").sd
        single_sd = np.array([p.estimate("theta_star").sd for p in res.per_trial.values()])
        if settings.fusion == "joint":
            assert fused_sd < min(single_sd) / 1.4
        else:
            assert fused_sd >= 0.99 / np.sqrt(np.sum(1 / single_sd ** 2))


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


def test_two_pivots_on_an_asymmetric_object():
    ds, res = run("asym", n_trials=2, x_c_prior_sd=None, width_sd=5e-4, edges=("near", "far"), prior_error=False)
    gt = ds.meta["ground_truth"]
    assert res.fused.x_c_source == "two_pivots"
    for k in ("m", "z_c", "x_c", "mu_t", "theta_star"):
        e = res.fused.estimate(k)
        assert abs(e.mean - gt[k]) < 4 * e.sd and abs(e.mean - gt[k]) / gt[k] < 0.01, k
    # each trial alone: the near one still gives the near-edge theta*, the far one cannot
    near, far = res.per_trial[1], res.per_trial[2]
    assert near.estimate("theta_star").mean == pytest.approx(gt["theta_star"], abs=4 * near.estimate("theta_star").sd)
    assert far.estimate("theta_star").mean is None and far.estimate("m").mean is None
    assert far.estimate("m_z_c").mean == pytest.approx(gt["m"] * gt["z_c"], rel=0.02)


def test_both_edges_without_width_keep_the_near_edge_quantities_right():
    ds, res = run("asym", n_trials=2, x_c_prior_sd=None, width_sd=None, edges=("near", "far"), prior_error=False)
    gt = ds.meta["ground_truth"]
    post = res.fused
    assert not post.identified and post.estimate("m").mean is None
    for k, truth in (("theta_star", gt["theta_star"]), ("m_x_c", gt["m"] * gt["x_c"]), ("m_z_c", gt["m"] * gt["z_c"])):
        e = post.estimate(k)
        assert abs(e.mean - truth) < 4 * e.sd, (k, e.mean, e.sd, truth)


def test_stale_tare_is_measured_by_the_out_of_contact_windows():
    noise = NoiseModel().scaled(stale_tare_force=0.05, stale_tare_torque=2e-3)
    ds, res = run("heart", seed=3, noise=noise, prior_error=False, x_c_prior_sd=5e-5)
    gt = ds.meta["ground_truth"]
    for k in ("m", "z_c", "theta_star"):
        e = res.fused.estimate(k)
        assert abs(e.mean - gt[k]) < 3 * e.sd, (k, e.mean, e.sd, gt[k])


def test_dead_sensor_trial_is_rejected_not_fused():
    from core.trial.records import FtStream
    ds = synthesize(OBJECTS["box"], n_trials=2, seed=0, spec=FAST, prior_error=False)
    idx, ft, pose, ov = ds.trials[1]
    dead = dataclasses.replace(ds, trials=(ds.trials[0], (idx, FtStream(ft.t, 0 * ft.wrench), pose, ov)))
    res = estimate(to_trial_set(dead))
    assert [i for i, _ in res.rejected] == [2] and "no contact force measured" in res.rejected[0][1]
    assert res.fused.estimate("m").mean == pytest.approx(0.676, rel=0.02)


def test_reversed_pivot_axis_says_so():
    ds = synthesize(OBJECTS["box"], seed=0, spec=FAST)
    idx, ft, pose, ov = ds.trials[0]
    ov = dict(ov, pivot=dict(ov["pivot"], axis=[-a for a in ov["pivot"]["axis"]]))
    res = estimate(to_trial_set(dataclasses.replace(ds, trials=((idx, ft, pose, ov),))))
    assert res.fused is None and "the wrong way about the pivot axis" in res.rejected[0][1]


def test_slid_object_or_bad_vision_pivot_is_flagged():
    ds = synthesize(OBJECTS["box"], n_trials=2, seed=0, spec=FAST, prior_error=False)
    idx, ft, pose, ov = ds.trials[1]
    piv = dict(ov["pivot"])
    piv["point"] = [piv["point"][0] + 0.02, piv["point"][1], piv["point"][2]]  # 20 mm = 10 SD off
    ds2 = dataclasses.replace(ds, trials=(ds.trials[0], (idx, ft, pose, dict(ov, pivot=piv))))
    res = estimate(to_trial_set(ds2))
    flagged = [w for w in res.warnings if "mm from the vision pivot" in w]
    assert len(flagged) == 1 and flagged[0].startswith("trial 02")
    widened = [w for w in res.warnings if "intervals widened" in w and "vision pivot" in w]
    assert len(widened) == 1 and widened[0].startswith("trial 02")
    assert not any("vision pivot" in w for w in estimate(to_trial_set(ds)).warnings)


def test_a_disagreeing_trial_is_flagged():
    ds = synthesize(OBJECTS["heart"], n_trials=3, seed=1, spec=FAST, prior_error=False)
    heavier = synthesize(dataclasses.replace(OBJECTS["heart"], z_c=0.115), n_trials=3, seed=1, spec=FAST)
    ds2 = dataclasses.replace(ds, trials=ds.trials[:2] + heavier.trials[2:])
    flagged = [w for w in estimate(to_trial_set(ds2)).warnings if "differs from the other trials'" in w]
    assert any(w.startswith("trial 03") for w in flagged)
    assert not any("differs from the other" in w for w in estimate(to_trial_set(ds)).warnings)


def test_a_group_of_a_near_and_a_far_trial_is_estimated_together():
    """The session's trials: each pair (near, far) a group, so each has an estimate of m."""
    ds = synthesize(OBJECTS["box"], n_trials=4, spec=FAST, x_c_prior_sd=None, width_sd=5e-4,
                    edges=("near", "far"), prior_error=False)
    ds = dataclasses.replace(ds, trials=[(i, ft, p, {**ov, "group": (i + 1) // 2}) for i, ft, p, ov in ds.trials])
    res = estimate(to_trial_set(ds))
    gt = ds.meta["ground_truth"]
    assert res.per_trial[1] is res.per_trial[2] and res.per_trial[3] is res.per_trial[4]
    assert res.per_trial[1] is not res.per_trial[3] and res.per_trial[1] is not res.fused
    for post in (res.per_trial[1], res.per_trial[3]):
        assert post.identified and post.x_c_source == "two_pivots"
        e = post.estimate("m")
        # (random effects: two pairs' scatter is estimated with a Student t of 2 degrees of
        # freedom, so the fused SD need not be below one pair's, as it is in the joint graph)
        assert abs(e.mean - gt["m"]) < 4 * e.sd
    joint = estimate(to_trial_set(ds), dataclasses.replace(EstimatorSettings(), fusion="joint"))
    assert joint.per_trial[1].estimate("m").sd > joint.fused.estimate("m").sd
    rep = build_report(res, to_trial_set(ds))
    assert rep["trials"][0]["estimates"]["m"] == rep["trials"][1]["estimates"]["m"]
    # without groups a far trial alone says m is not identified
    plain = estimate(to_trial_set(dataclasses.replace(ds, trials=[(i, ft, p, {k: v for k, v in ov.items() if k != "group"})
                                                                   for i, ft, p, ov in ds.trials])))
    assert not plain.per_trial[2].identified


def test_the_far_edge_missing_falls_back_to_vision_s_x_c_prior_and_says_so():
    """A session planned two pivots (meta.json: width, no x_c) and stopped after the near edge:
    vision's prior (meta.json's vision_x_c_prior) gives m its length - the same estimate as the
    prior given as x_c - with a warning; with the far edge there, it is not used."""
    ds, _ = run("box", x_c_prior_sd=None, width_sd=5e-4, prior_error=False)
    ts = to_trial_set(ds)
    gt = ds.meta["ground_truth"]
    vision = Gaussian1(gt["x_c"] + 0.004, 0.029)  # a footprint's centroid: off, and wide
    res = estimate(dataclasses.replace(ts, meta=dataclasses.replace(ts.meta, x_c_fallback=vision)))
    assert res.fused.identified and res.fused.x_c_source == "prior"
    assert any("vision's prior" in w and "no far-edge trial" in w for w in res.warnings), res.warnings
    given = estimate(dataclasses.replace(ts, meta=dataclasses.replace(ts.meta, x_c=vision)))
    for k in ("m", "z_c"):
        assert res.fused.estimate(k).mean == pytest.approx(given.fused.estimate(k).mean, rel=1e-9)
        assert abs(res.fused.estimate(k).mean - gt[k]) < 1.96 * res.fused.estimate(k).sd
    ds2, _ = run("box", n_trials=2, x_c_prior_sd=None, width_sd=5e-4, edges=("near", "far"), prior_error=False)
    ts2 = to_trial_set(ds2)
    both = estimate(dataclasses.replace(ts2, meta=dataclasses.replace(ts2.meta, x_c_fallback=vision)))
    assert both.fused.x_c_source == "two_pivots" and not any("vision's prior" in w for w in both.warnings)
