"""Sim cell (issue 3): the flashlight, whose round base gives a point pivot that nothing but
friction holds in yaw, tips about one point of its rim under the scripted press-and-pull without
swirling, and the trial it leaves estimates m and z_c (x_c given)."""
import math

import numpy as np
import pytest

from core.noise import NoiseModel
from core.trial.reader import read_trial_set
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from fgtip.estimator import resolve_priors
from fgtip.settings import EstimatorSettings
from fgtip.streaming import StreamingEstimator
from scenes import scripted
from scenes.cell import object_pose, place, yaw_change
from scenes.objects import load_spec
from tests.helpers import estimate, write_scripted_trial

pytestmark = pytest.mark.sim

# (pivot x, pivot y, yaw) in {B}; CI runs the first, FGTIP_FULL=1 all
POSES = [(0.42, 0.12, 0.4), pytest.param((0.40, -0.10, -0.5), marks=pytest.mark.slow),
         pytest.param((0.45, 0.0, 0.0), marks=pytest.mark.slow)]


@pytest.fixture(scope="module", params=POSES, ids=lambda p: "pose={:g},{:g},{:g}".format(*p))
def flashlight_trial(request, tmp_path_factory):
    px, py, yaw = request.param
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=3)
    rob = SimRobot(w, ft)
    spec = load_spec("flashlight")
    rob.move_to(scripted.tip_pose(np.array([px - 0.02, py, spec.top_height + 0.06])), 0.1)
    obj = place(w, spec, px + spec.near_edge_x * math.cos(yaw), py + spec.near_edge_x * math.sin(yaw), yaw)
    w.step(300)
    T0 = object_pose(w, obj)
    rim_P = np.array([spec.near_edge_x, 0.0, 0.0, 1.0])  # the rim point facing the robot, in {P}
    track = []  # (tilt [rad], yaw change [rad], rim point in {B})

    def watch(world):
        T = object_pose(world, obj)
        track.append((math.acos(min(1.0, T[2, 2])), yaw_change(T0, T), (T @ rim_P)[:3]))
    w.every(50, watch)
    ft_s, pose_s, meta = scripted.run(w, rob, ft, obj)
    T1 = object_pose(w, obj)
    w.close()
    d = write_scripted_trial(str(tmp_path_factory.mktemp("flashlight")), spec, ft_s, pose_s, meta)
    return d, spec, T0, T1, track


def test_it_tips_about_one_rim_point_without_swirling(flashlight_trial):
    _, spec, T0, T1, track = flashlight_trial
    tilt = np.array([t[0] for t in track])
    yaw = np.array([t[1] for t in track])
    rim = np.array([t[2] for t in track])
    assert tilt.max() > math.radians(10)  # tipped most of the way to theta* = 16.6 deg
    assert np.abs(yaw).max() < math.radians(2)
    tipped = tilt > math.radians(2)
    assert np.linalg.norm(rim[tipped] - rim[0], axis=1).max() < 1e-3  # the pivot point stayed put
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=2e-3)  # set back down where it stood


def test_the_trial_estimates_m_and_z_c_within_3_percent(flashlight_trial):
    d, spec, *_ = flashlight_trial
    rep = estimate(d)
    for k in ("m", "z_c"):
        assert rep["estimates"][k]["mean"] == pytest.approx(spec.truth()[k], rel=0.03), k


def test_the_live_posterior_on_the_sim_stream_agrees(flashlight_trial):
    """The streaming estimator sees the same tool gravity and pad deflection as the batch."""
    d, spec, *_ = flashlight_trial
    ts = read_trial_set(d)
    st = EstimatorSettings()
    tr = ts.trials[0]
    se = StreamingEstimator(tr.meta, resolve_priors(ts, st), None, st)
    ft = np.column_stack([tr.ft.t, tr.ft.wrench])
    pose = np.column_stack([tr.pose.t, tr.pose.base_t_tip, tr.pose.base_q_tip, tr.pose.state])
    post, t_prev = None, -1.0
    for a in range(0, len(ft), 100):  # 0.2 s chunks, each with the poses up to its last sample
        t1 = ft[min(a + 99, len(ft) - 1), 0]
        post = se.feed(ft[a:a + 100], pose[(pose[:, 0] > t_prev) & (pose[:, 0] <= t1)]) or post
        t_prev = t1
    for k in ("m", "z_c"):
        e = post.estimate(k)
        assert abs(e.mean - spec.truth()[k]) < 3 * e.sd, k
