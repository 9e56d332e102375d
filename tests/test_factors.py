"""Every residual's Jacobian against central finite differences, at and away from rest, both
edges; and the GTSAM factors' linearisation against the same numbers."""
import gtsam
import numpy as np
import pytest

from core.models import residuals as res
from fgtip.graph.factors import block_factor, huber_weights
from fgtip.graph.keys import object_var, trial_var

pytestmark = pytest.mark.unit

EPS = 1e-7


def make_block(theta, far=False, seed=0):
    rng = np.random.default_rng(seed)
    n = len(theta)
    rest = np.array([-0.012, 0.31])
    c, s = np.cos(theta), np.sin(theta)
    tip = np.column_stack([rest[0] * c + rest[1] * s, -rest[0] * s + rest[1] * c]) + 1e-3
    return res.TipBlock(tau_y=rng.normal(0.3, 0.05, n), force_xz=rng.normal([1.5, -6.0], 0.3, (n, 2)),
                        tip_q=tip, tip_q_rest=rest + 1e-3, sensor_q=tip + [0.004, 0.12],
                        dt_tare=np.linspace(1, 20, n), sign=np.where(np.arange(n) % 2, -1, 1),
                        far_edge=far, gravity=9.81)


POINT = dict(m=0.7, x_c=0.05, z_c=0.15, width=0.1, b=0.01, delta=np.array([0.0015, -0.001]),
             drift=np.array([1e-3, -2e-3, 1e-4]), offset=np.array([0.02, -0.03, 1e-3]))


def numeric(fun, x0):
    x0 = np.atleast_1d(np.asarray(x0, float))
    cols = []
    for i in range(len(x0)):
        d = np.zeros_like(x0)
        d[i] = EPS * max(1.0, abs(x0[i]))
        cols.append((fun(x0 + d) - fun(x0 - d)) / (2 * d[i]))
    return np.column_stack(cols)


@pytest.mark.parametrize("far", [False, True])
@pytest.mark.parametrize("theta_max", [0.0, 0.3])
def test_tip_torque_jacobian(far, theta_max):
    blk = make_block(np.linspace(0, theta_max, 40), far)
    r0, J = res.tip_torque(blk, **POINT)
    for name in POINT:
        def f(x, name=name):
            kw = dict(POINT)
            kw[name] = x if np.ndim(POINT[name]) else float(x[0])
            return res.tip_torque(blk, **kw)[0]
        np.testing.assert_allclose(J[name], numeric(f, POINT[name]), rtol=1e-5, atol=1e-7, err_msg=name)


def test_tip_torque_vanishes_on_exact_data():
    theta = np.linspace(0.01, 0.3, 30)
    blk = make_block(theta)
    kw = dict(POINT, delta=np.zeros(2), drift=np.zeros(3), offset=np.zeros(3), b=0.0)
    th, _ = res.tilt(blk, kw["delta"])
    tau = kw["m"] * 9.81 * (kw["x_c"] * np.cos(th) - kw["z_c"] * np.sin(th))
    blk = res.TipBlock(tau, blk.force_xz, blk.tip_q, blk.tip_q_rest, blk.sensor_q, blk.dt_tare,
                       blk.sign, False, 9.81)
    np.testing.assert_allclose(res.tip_torque(blk, **kw)[0], 0, atol=1e-14)


def test_arc_slip_and_window_jacobians():
    pts = np.random.default_rng(1).normal(0, 0.2, (20, 2)) + [0, 0.3]
    d, R = np.array([0.001, -0.002]), 0.3
    r, J = res.arc(pts, d, R)
    np.testing.assert_allclose(J["delta"], numeric(lambda x: res.arc(pts, x, R)[0], d), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(J["radius"], numeric(lambda x: res.arc(pts, d, x[0])[0], [R]), rtol=1e-6)
    r, J = res.slip(1.0, 0.2, 9.81, 0.15, 0.7)
    np.testing.assert_allclose(J["mu_t"], numeric(lambda x: res.slip(1.0, 0.2, 9.81, x[0], 0.7)[0], [0.15]), rtol=1e-6)
    np.testing.assert_allclose(J["m"], numeric(lambda x: res.slip(1.0, 0.2, 9.81, 0.15, x[0])[0], [0.7]), rtol=1e-6)
    k = np.array([1e-3, 2e-3, 3e-5])
    o = np.array([0.01, -0.02, 2e-4])
    r, J = res.drift_window(12.0, np.array([0.01, 0.02, 1e-4]), k, o)
    np.testing.assert_allclose(J["drift"], numeric(lambda x: res.drift_window(12.0, np.zeros(3), x, o)[0], k), rtol=1e-6)
    np.testing.assert_allclose(J["offset"], numeric(lambda x: res.drift_window(12.0, np.zeros(3), k, x)[0], o), rtol=1e-6)


@pytest.mark.parametrize("huber", [None, 1.345])
def test_block_factor_linearises_like_the_residual(huber):
    blk = make_block(np.linspace(0, 0.3, 50))
    vars_ = [object_var("m"), object_var("x_c"), object_var("z_c"), trial_var("b", 1),
             trial_var("delta", 1), trial_var("drift", 1), trial_var("offset", 1)]
    names = [v.name for v in vars_]
    sigma = 0.02

    def fn(v):
        r, J = res.tip_torque(blk, v["m"], v["x_c"], v["z_c"], 0.0, v["b"], v["delta"], v["drift"], v["offset"])
        return r, {k: J[k] for k in names}
    f = block_factor(vars_, fn, sigma, len(blk), huber)
    vals = gtsam.Values()
    for v in vars_:
        vals.insert(v.key, POINT[v.name] if v.dim > 1 else float(POINT[v.name]))
    jf = gtsam.JacobianFactor.cast(f.linearize(vals)) if hasattr(gtsam.JacobianFactor, "cast") else f.linearize(vals)
    A, b = jf.jacobian()
    r, J = fn({v.name: POINT[v.name] for v in vars_})
    w = np.ones_like(r) if huber is None else huber_weights(r / sigma, huber)
    J_full = np.hstack([J[n] for n in names]) * np.sqrt(w)[:, None] / sigma
    np.testing.assert_allclose(A, J_full, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b, -np.sqrt(w) * r / sigma, rtol=1e-9, atol=1e-12)
    if huber is not None:
        assert (w < 1).any()  # the test point has outliers, so the weights were exercised
