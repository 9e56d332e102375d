import math

import numpy as np
import pytest

from core.models.filters import median_savgol
from core.models.moment import critical_angle, gravity_moment
from core.models.phases import lifted_mask, quiet_runs, segments
from core.models.slip import slip_force
from core.models.slip_onset import find_knee
from core.models.tilt import axis_from_arc, fit_circle, plane_angle, tilt_from_fingertip

pytestmark = pytest.mark.unit


def test_moment_at_rest_and_at_critical_angle():
    m, x, z, g = 0.676, 0.05, 0.15, 9.81
    assert gravity_moment(0.0, m, x, z, g) == pytest.approx(m * g * x)
    th = critical_angle(x, z)
    assert th == pytest.approx(math.atan2(x, z))
    assert gravity_moment(th, m, x, z, g) == pytest.approx(0.0, abs=1e-12)
    assert gravity_moment(th + 0.1, m, x, z, g) < 0  # past theta* gravity tips it further


def test_slip_force_adds_the_press():
    assert slip_force(0.2, 1.0, 0.0, 10.0) == pytest.approx(2.0)
    assert slip_force(0.2, 1.0, 5.0, 10.0) == pytest.approx(3.0)


def test_tilt_adds_the_rotation_about_y():
    q0 = np.array([-0.012, 0.31])
    for th in (0.0, 0.05, 0.3, -0.2):
        c, s = math.cos(th), math.sin(th)
        q = np.array([q0[0] * c + q0[1] * s, -q0[0] * s + q0[1] * c])
        assert tilt_from_fingertip(q, q0) == pytest.approx(th, abs=1e-12)


def test_tilt_wraps_across_pi():
    q0 = np.array([0.001, -1.0])  # just past the -z axis
    q = np.array([-0.001, -1.0])
    assert plane_angle(q) - plane_angle(q0) == pytest.approx(-2 * math.pi + 0.002, abs=1e-6)
    assert tilt_from_fingertip(q, q0) == pytest.approx(0.002, abs=1e-6)


def test_circle_fit_exact_on_an_arc():
    th = np.linspace(0.1, 0.5, 50)
    pts = np.column_stack([0.003 + 0.3 * np.sin(th), -0.002 + 0.3 * np.cos(th)])
    c, r = fit_circle(pts)
    np.testing.assert_allclose(c, [0.003, -0.002], atol=1e-9)
    assert r == pytest.approx(0.3, abs=1e-9)


def test_axis_from_arc_recovers_a_yawed_axis():
    yaw = 0.4
    x_O = np.array([-math.cos(yaw), -math.sin(yaw), 0.0])
    th = np.linspace(0, 0.3, 200)
    pts = 0.3 * (np.sin(th)[:, None] * x_O + np.cos(th)[:, None] * np.array([0, 0, 1.0]))
    axis, travel = axis_from_arc(pts, np.array([math.sin(yaw), -math.cos(yaw), 0.0]))
    np.testing.assert_allclose(axis, np.cross([0, 0, 1.0], x_O), atol=1e-9)
    assert travel > 0.01


def test_median_savgol_keeps_a_cubic_and_removes_a_spike():
    t = np.linspace(0, 1, 501)
    x = 1 + t - 0.3 * t ** 2 + 0.5 * t ** 3  # monotone: a running median keeps it exactly
    np.testing.assert_allclose(median_savgol(x), x, atol=1e-9)
    y = x.copy()
    y[250] += 5.0
    assert abs(median_savgol(y)[250] - x[250]) < 1e-3  # the 5.0 spike is gone ...
    assert abs(median_savgol(y, median_window=1)[250] - x[250]) > 0.05  # ... which SG alone cannot do


def test_segments_and_lifted_mask():
    state = np.array([1, 1, 2, 3, 3, 3, 4, 4, 5])
    assert segments(state) == [(1, 0, 2), (2, 2, 3), (3, 3, 6), (4, 6, 8), (5, 8, 9)]
    theta = np.array([0, 0, 0, 0.0, 0.01, 0.02, 0.01, 0.0, 0.0])
    np.testing.assert_array_equal(lifted_mask(theta, state, 0.005),
                                  [0, 0, 0, 0, 1, 1, 1, 0, 0])


def test_quiet_runs():
    f = np.r_[np.zeros(30), np.ones(10), np.zeros(5), np.zeros(0), np.ones(3), np.zeros(25)]
    assert quiet_runs(f, 0.5, 20) == [(0, 30), (48, 73)]


@pytest.mark.parametrize("plateau_slope", [0.0, 0.3])
def test_knee_of_a_ramp_then_plateau(plateau_slope):
    rng = np.random.default_rng(0)
    t = np.arange(0, 6, 0.002)
    f = np.where(t < 2.0, 3.0 * t, 6.0 + plateau_slope * (t - 2.0)) + rng.normal(0, 0.03, len(t))
    k = find_knee(t + 10.0, f)
    assert k.t == pytest.approx(12.0, abs=0.02)
    assert k.level == pytest.approx(6.0, abs=0.03)
    assert k.ramp_slope == pytest.approx(3.0, rel=0.02)
    assert k.plateau_slope == pytest.approx(plateau_slope, abs=0.02)
