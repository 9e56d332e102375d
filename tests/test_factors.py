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


ROLL = dict(rho=0.0015)


def rolling_path(theta, rho, delta, q_rest):
    """Forward kinematics of an object rolling on an edge of rounding rho: centre c0 = delta +
    (0, rho) translates by rho theta, the body turns by theta (from z_O towards x_O) about it."""
    c0 = np.asarray(delta) + [0.0, rho]
    v = np.asarray(q_rest) - c0
    c, s = np.cos(theta), np.sin(theta)
    rot = np.column_stack([c * v[0] + s * v[1], -s * v[0] + c * v[1]])
    return c0 + np.column_stack([rho * theta, np.zeros_like(theta)]) + rot


@pytest.mark.parametrize("far", [False, True])
@pytest.mark.parametrize("arm_shift", [0.0, -0.002])
def test_rolling_tip_torque_jacobian(far, arm_shift):
    blk = make_block(np.linspace(0, 0.3, 40), far)
    point = dict(POINT, **ROLL)
    _, J = res.tip_torque(blk, **point, arm_shift=arm_shift)
    for name in point:
        def f(x, name=name):
            kw = dict(point)
            kw[name] = x if np.ndim(point[name]) else float(x[0])
            return res.tip_torque(blk, **kw, arm_shift=arm_shift)[0]
        np.testing.assert_allclose(J[name], numeric(f, point[name]), rtol=1e-5, atol=1e-7, err_msg=name)


def test_rolling_arc_jacobian():
    rest = np.array([-0.02, 0.25])
    pts = rolling_path(np.linspace(0, 0.25, 30), 0.002, [0.001, -0.0005], rest) + 2e-4
    d, R, rho = np.array([0.0012, -0.0004]), 0.251, 0.0021
    _, J = res.arc(pts, d, R, rho, rest)
    np.testing.assert_allclose(J["delta"], numeric(lambda x: res.arc(pts, x, R, rho, rest)[0], d), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(J["radius"], numeric(lambda x: res.arc(pts, d, x[0], rho, rest)[0], [R]), rtol=1e-6)
    np.testing.assert_allclose(J["rho"], numeric(lambda x: res.arc(pts, d, R, x[0], rest)[0], [rho]), rtol=1e-5, atol=1e-9)


def test_rolling_tilt_and_arc_recover_the_forward_kinematics():
    theta = np.linspace(0.0, 0.4, 25)
    rho, delta, rest = 0.004, np.array([0.0008, -0.0003]), np.array([-0.03, 0.2])
    path = rolling_path(theta, rho, delta, rest)
    blk = res.TipBlock(np.zeros(25), np.zeros((25, 2)), path, rest, np.zeros((25, 2)), np.zeros(25),
                       np.ones(25), False, 9.81)
    np.testing.assert_allclose(res.tilt(blk, delta, rho)[0], theta, atol=1e-12)
    R = np.linalg.norm(rest - delta - [0, rho])
    np.testing.assert_allclose(res.arc(path, delta, R, rho, rest)[0], 0, atol=1e-12)
    assert np.abs(res.tilt(blk, delta)[0] - theta).max() > 1e-4  # a fixed pivot would not
    assert np.ptp(res.arc(path, delta, R)[0]) > 1e-4


def test_rolling_tip_torque_vanishes_on_a_rolling_moment_balance():
    """Data made from the statics of the rolled body, independently of tip_torque: the applied
    force F at the fingertip balances gravity about the moving contact, the contact's reaction
    has no moment there; the sensor reports the moment about vision's pivot (the origin)."""
    m, g, rho, delta = 1.3, 9.81, 0.003, np.array([-0.0007, 0.0004])
    theta = np.linspace(0.0, 0.35, 20)
    rest = np.array([-0.04, 0.22])
    tip = rolling_path(theta, rho, delta, rest)
    c0 = delta + [0.0, rho]
    com_rest = np.array([-0.045, 0.11])  # (x_O, z_O) from vision's pivot at rest
    com = rolling_path(theta, rho, delta, com_rest)
    contact = np.column_stack([delta[0] + rho * theta, np.full_like(theta, delta[1])])
    fz = -np.linspace(8.0, 3.0, len(theta))  # pressing down
    lever = tip - contact
    # moment_y of (F about contact) + (gravity about contact) = 0, moment_y = z F_x - x F_z
    fx = (-(com - contact)[:, 0] * m * g + lever[:, 0] * fz) / lever[:, 1]
    tau_origin = tip[:, 1] * fx - tip[:, 0] * fz  # the moment of F about vision's pivot
    blk = res.TipBlock(tau_origin, np.column_stack([fx, fz]), tip, rest, np.zeros((20, 2)), np.zeros(20),
                       np.ones(20), False, g)
    x_c = -(com_rest[0] - c0[0])  # the CoM's horizontal distance from the contact at rest
    z_c = com_rest[1] - delta[1]  # its height above the table
    r, _ = res.tip_torque(blk, m, x_c, z_c, 0.0, 0.0, delta, np.zeros(3), np.zeros(3), rho=rho)
    np.testing.assert_allclose(r, 0, atol=1e-12)
    r_face, _ = res.tip_torque(blk, m, x_c + rho, z_c, 0.0, 0.0, delta, np.zeros(3), np.zeros(3),
                               rho=rho, arm_shift=-rho)  # x_c from the face, rho outside the contact
    np.testing.assert_allclose(r_face, 0, atol=1e-12)
    assert np.abs(res.tip_torque(blk, m, x_c, z_c, 0.0, 0.0, delta, np.zeros(3), np.zeros(3))[0]).max() > 1e-3
