"""The rolling-edge model (core.models.residuals: tilt, tip_torque, arc with rho) on synthetic
trials of an object whose base edges are rounded: the generator's statics are written apart
from the estimator's residuals (fgtip.synth.generator)."""
import dataclasses

import numpy as np
import pytest

from core.models import residuals as res
from fgtip.estimator import estimate
from fgtip.settings import EstimatorSettings
from fgtip.synth.dataset import synthesize, to_trial_set, write_dataset
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST, load_json, run_cli

pytestmark = pytest.mark.unit

RHO = 0.003  # [m] a moulded base's rounding


def two_edges(edge_radius: float, seed: int = 3):
    obj = dataclasses.replace(OBJECTS["box"], edge_radius=edge_radius)
    ds = synthesize(obj, n_trials=2, seed=seed, spec=FAST, edges=("near", "far"), x_c_prior_sd=None,
                    width_sd=5e-4, prior_error=False)
    return ds.meta["ground_truth"], to_trial_set(ds)


def rel_errors(gt, result):
    return {k: result.fused.estimate(k).mean / gt[k] - 1 for k in ("m", "z_c", "mu_t")}


def test_a_sharp_pivot_is_biased_on_a_rounded_edge():
    gt, ts = two_edges(RHO)
    e = rel_errors(gt, estimate(ts, EstimatorSettings()))
    assert e["m"] < -0.03 and e["z_c"] > 0.03, e


def test_the_rolling_edge_recovers_a_rounded_edge_object():
    gt, ts = two_edges(RHO)
    r = estimate(ts, EstimatorSettings(edge_radius_range_m=(RHO, RHO)))
    for k, e in rel_errors(gt, r).items():
        assert abs(e) < 0.003, (k, e)
        assert abs(r.fused.estimate(k).mean - gt[k]) < 2 * r.fused.estimate(k).sd, k


def test_an_edge_radius_range_widens_the_interval_over_the_middle_s_error():
    """A sharp edge fitted with the range 0-2 mm (its middle 1 mm off): the spread is a
    uniform error, so the interval widens to cover what the middle costs."""
    gt, ts = two_edges(0.0)
    exact = estimate(ts, EstimatorSettings(edge_radius_range_m=(0.0, 0.0))).fused
    ranged = estimate(ts, EstimatorSettings(edge_radius_range_m=(0.0, 2e-3))).fused
    for k in ("m", "z_c"):
        e = ranged.estimate(k)
        assert abs(e.mean - gt[k]) > 2 * exact.estimate(k).sd, k  # the middle is off ...
        assert abs(e.mean - gt[k]) < 2 * e.sd, k  # ... and the interval says so
        assert e.sd > 1.5 * exact.estimate(k).sd, k


@pytest.mark.parametrize("far", [False, True])
def test_amplitudes_jacobian_with_a_rolling_edge(far):
    phi = np.array([0.4, 1.1])
    x = dict(m=0.7, x_c=0.05, z_c=0.15, width=0.1)
    _, J = res.amplitudes(phi, **x, far_edge=far, gravity=9.81, arm_shift=-0.002, rho=0.003)
    for name, x0 in x.items():
        def f(v, name=name):
            kw = dict(x, **{name: v})
            return res.amplitudes(phi, **kw, far_edge=far, gravity=9.81, arm_shift=-0.002, rho=0.003)[0]
        num = (f(x0 + 1e-7) - f(x0 - 1e-7)) / 2e-7
        np.testing.assert_allclose(J[name][:, 0], num, rtol=1e-6, atol=1e-9, err_msg=name)


def test_the_estimate_cli_takes_the_edge_radius(tmp_path):
    obj = dataclasses.replace(OBJECTS["box"], edge_radius=RHO)
    ds = synthesize(obj, n_trials=2, seed=3, spec=FAST, edges=("near", "far"), x_c_prior_sd=None,
                    width_sd=5e-4, prior_error=False)
    d = write_dataset(ds, str(tmp_path / "box"))
    out = tmp_path / "r.json"
    assert run_cli("-m", "fgtip.estimate", d, "--edge-radius", f"{RHO}", "--out", str(out), "--quiet").returncode == 0
    rep = load_json(out)
    assert rep["settings"]["edge_radius_range_m"] == [RHO, RHO]
    assert abs(rep["estimates"]["z_c"]["mean"] / ds.meta["ground_truth"]["z_c"] - 1) < 0.003


@pytest.mark.parametrize("arg", ["0.002,0.001", "-0.001", "a"])
def test_a_bad_edge_radius_is_one_line_naming_the_option(tmp_path, arg):
    p = run_cli("-m", "fgtip.estimate", str(tmp_path), f"--edge-radius={arg}")
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "--edge-radius" in p.stderr and "Traceback" not in p.stderr
