"""Objects nobody tuned for: the URDFs (and meshes) a BoxCase or PrismCase writes read back with
their truth, and the seeded draw stays in its ranges."""
import numpy as np
import pytest

from scenes.objects import ObjectError, load_spec
from scenes.random_objects import ISSUE21, BoxCase, PrismCase, Ranges, draw, press_to_tip

pytestmark = pytest.mark.sim


@pytest.mark.parametrize("case", ISSUE21, ids=lambda c: c.name)
def test_a_written_box_reads_back_with_its_parameters(case, tmp_path):
    spec = load_spec(case.write(str(tmp_path)))
    for k, v in (("m", case.m), ("x_c", case.x_c), ("z_c", case.z_c), ("mu_t", case.mu_t), ("width", case.W),
                 ("top_height", case.H)):
        assert spec.truth()[k] == pytest.approx(v, abs=1e-6), k


def test_a_com_outside_the_box_is_refused():
    with pytest.raises(ValueError, match="outside the box"):
        BoxCase("bad", 0.1, 0.1, 0.1, 1.0, 0.12, 0.05, 0.3, (0.45, 0.0, 0.0), 0).urdf()


def _prism(**kw):
    base = dict(name="p", W=0.12, D=0.10, H=0.2, m=0.8, x_c=0.05, z_c=0.08, mu_t=0.3, pose=(0.46, 0.0, 0.0), seed=0,
                near_frac=0.7, far_frac=0.4, x_mid=-0.01)
    return PrismCase(**{**base, **kw})


def test_a_written_prism_reads_back_with_its_parameters(tmp_path):
    case = _prism()
    spec = load_spec(case.write(str(tmp_path)))
    for k, v in (("m", case.m), ("x_c", case.x_c), ("z_c", case.z_c), ("mu_t", case.mu_t), ("width", case.W),
                 ("top_height", case.H)):
        assert spec.truth()[k] == pytest.approx(v, abs=1e-6), k
    assert spec.source == str(tmp_path / "p.urdf")


def test_a_prisms_inertia_is_physical():
    case = _prism(near_frac=1.0, far_frac=0.3)
    mesh = case.mesh()
    assert mesh.is_watertight and mesh.volume > 0
    I = case.m * mesh.moment_inertia / mesh.volume
    ev = np.linalg.eigvalsh(I)
    assert ev.min() > 0
    assert ev[0] + ev[1] >= ev[2]  # the triangle inequality MuJoCo and Drake check


def test_a_prisms_near_edge_is_its_straight_side():
    o = _prism(near_frac=0.6).outline()
    near = o[np.isclose(o[:, 0], o[:, 0].max())]
    assert len(near) == 2 and np.ptp(near[:, 1]) == pytest.approx(0.6 * 0.10)


def test_a_missing_mesh_is_named(tmp_path):
    case = _prism()
    path = case.write(str(tmp_path))
    (tmp_path / "p.obj").unlink()
    with pytest.raises(ObjectError, match=r"collision/mesh p\.obj: unreadable"):
        load_spec(path)


def test_the_draw_is_reproducible_and_within_its_ranges():
    rejected = []
    a, b = draw(12, 3, rejected=rejected), draw(12, 3)
    assert a == b and draw(12, 4) != a
    r = Ranges()
    assert {type(c) for c in a} == {BoxCase, PrismCase}
    for c in a:
        assert r.W[0] <= c.W <= r.W[1] and r.H[0] <= c.H <= r.H[1] and r.m[0] <= c.m <= r.m[1]
        assert 0 < c.x_c < c.W and 0 < c.z_c < c.H and r.mu_t[0] <= c.mu_t <= r.mu_t[1]
        assert c.pose[0] == pytest.approx(r.near_edge_x + c.W / 2, abs=1e-4) and abs(c.pose[2]) <= r.yaw[1]
        assert max(press_to_tip(c)) <= r.envelope_press_N
    assert all(max(press_to_tip(c)) > r.envelope_press_N for c in rejected)


def test_the_press_to_tip_a_heavy_slippery_box_needs_follows_the_onset_physics():
    """2 kg, mu_t 0.2, CoM 60 mm from the near edge, 0.15 m tall, pressed 12 mm in: tipping first
    needs mu_t (m g + F) > (m g x_c + F a) / h, so F > m g (x_c - mu_t h) / (mu_t h - a); the
    finger (mu_f 0.9) holds the pull (m g x_c + F a) / h."""
    c = BoxCase("b", 0.12, 0.1, 0.15, 2.0, 0.06, 0.07, 0.2, (0.46, 0.0, 0.0), 0)
    near, _ = press_to_tip(c)
    g = 9.81
    slide = 2.0 * g * (0.06 - 0.2 * 0.15) / (0.2 * 0.15 - 0.012)
    finger = 2.0 * g * 0.06 / 0.15 / (0.9 - 0.012 / 0.15)
    assert near == pytest.approx(max(slide, finger), rel=1e-6) and near > 20.0


def test_a_prism_stands_in_the_cell(tmp_path):
    from drivers.sim.world import SimWorld
    from scenes.cell import object_pose, place
    case = _prism()
    spec = load_spec(case.write(str(tmp_path)))
    w = SimWorld()
    try:
        obj = place(w, spec, *case.pose)
        w.step(300)
        T0 = object_pose(w, obj)
        w.step(500)
        T1 = object_pose(w, obj)
    finally:
        w.close()
    assert abs(T0[2, 3]) < 2e-3
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=5e-4)


def test_issue_21s_eight_boxes_lie_inside_the_press_envelope():
    assert all(max(press_to_tip(c)) <= Ranges().envelope_press_N for c in ISSUE21)


def test_a_narrow_hexagonal_prism_is_perceived_by_its_edge(tmp_path):
    """Issue 21's rand1_08 (61 mm deep, its widest point 17 mm behind the near edge) at yaw 0.092
    rad: perception took it for a round footprint (axis 3 deg off, width +7 mm) until the front's
    support line was looked for past the broken hull."""
    import math

    from fgtip.perception.pipeline import perceive
    from scenes.show import capture_scene
    case = PrismCase("p8", 0.1117, 0.0606, 0.1777, 1.211, 0.0382, 0.0838, 0.322, (0.4559, 0.018, 0.092), 0,
                     near_frac=0.947, far_frac=0.742, x_mid=0.0173)
    spec = load_spec(case.write(str(tmp_path)))
    p = perceive([c for _, _, c in capture_scene(spec, case.pose, 1008, True)])
    assert not p.round_footprint
    yaw = math.atan2(p.pivot_axis[0], -p.pivot_axis[1])
    assert abs(math.degrees(yaw - case.pose[2])) < 1.0 and abs(p.width - case.W) < 2e-3
