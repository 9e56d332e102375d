"""Perception's geometry functions on synthetic faces and boundaries: each at its intended case
and at the case it must refuse."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fgtip.perception.boundary import merged_front
from fgtip.perception.face import FaceSeen, footprint_face, grown
from fgtip.perception.footprint import Pivot2D, back_support, corner_apex
from fgtip.perception.occlusion import RayOcclusion
from fgtip.perception.segment import TableSeen
from fgtip.perception.settings import PerceptionSettings

pytestmark = pytest.mark.unit

S = PerceptionSettings()


def _area(outline_inside, lo, hi, spacing=0.0013, seed=0):
    """Face points on a pixel-like grid inside a shape (a predicate on xy)."""
    x, y = np.meshgrid(np.arange(lo[0], hi[0], spacing), np.arange(lo[1], hi[1], spacing))
    xy = np.column_stack([x.ravel(), y.ravel()])
    xy += np.random.default_rng(seed).normal(0, 0.0002, xy.shape)
    return xy[outline_inside(xy)]


# ---- corner_apex ----------------------------------------------------------------------------
def _v_samples(half_angle_deg, apex_u=0.1, lost=0.002, span=0.05):
    v = np.arange(-span, span, 0.002) + 0.001
    u = apex_u - np.abs(v) / math.tan(math.radians(half_angle_deg))
    return v, np.minimum(u, apex_u - lost)  # the tip blunted as a camera sees it


def test_corner_apex_recovers_a_blunted_90_degree_corner():
    v, u = _v_samples(45)
    assert corner_apex(v, u) == pytest.approx(0.1, abs=2e-4)


def test_corner_apex_refuses_a_round_end_and_a_flat_one():
    v = np.arange(-0.027, 0.027, 0.002) + 0.001
    for r in (0.028, 0.08):
        vv = v * r / 0.028
        assert corner_apex(vv, np.sqrt(r ** 2 - vv ** 2)) is None
    assert corner_apex(v, np.full_like(v, 0.1)) is None


# ---- grown ----------------------------------------------------------------------------------
def test_grown_moves_a_flat_edge_by_the_loss_and_a_45_degree_side_by_loss_over_cos():
    v = np.arange(0.0, 0.04, 0.002)
    np.testing.assert_allclose(grown(v, np.full_like(v, 0.05), 0.002) - 0.05, 0.002)
    np.testing.assert_allclose(grown(v, 0.05 - v, 0.002) - (0.05 - v), 0.002 * math.sqrt(2))


def test_grown_gives_the_bins_beside_a_corner_the_edge_s_growth():
    v = np.arange(0.0, 0.04, 0.002)
    u = np.where(v < 0.03, 0.05, 0.05 - 5 * (v - 0.03))  # an edge, then a side turning away
    g = grown(v, u, 0.002) - u
    assert np.allclose(g[v < 0.029], 0.002)  # not sqrt(5) x, from the slope across the corner


# ---- merged_front ---------------------------------------------------------------------------
def test_merged_front_keeps_the_face_where_seen_and_the_walls_elsewhere():
    from fgtip.perception.boundary import front_samples
    rng = np.random.default_rng(0)
    walls = front_samples(rng.normal(0.012, 1e-4, 3000), rng.uniform(0.0, 0.006, 3000), 0.002)  # 3 bins
    face = front_samples(rng.uniform(-0.05, 0.010, 9000), rng.uniform(0.002, 0.010, 9000), 0.002, stat="area",
                         min_points=2)  # 4 bins
    v, u = merged_front(walls, face, 0.002)
    np.testing.assert_allclose(v, [0.001, 0.003, 0.005, 0.007, 0.009])  # every bin, at its centre
    assert u[0] == pytest.approx(0.012, abs=5e-4) and np.all(u[1:] <= 0.010)


def test_grown_on_a_short_flat_boundary_is_the_flat_growth():
    v = np.arange(4) * 0.002 + 0.001
    np.testing.assert_allclose(grown(v, np.zeros(4), 0.001), 0.001)


# ---- back_support ---------------------------------------------------------------------------
def _pivot_at_x0():
    return Pivot2D(np.array([0.0, 0.0]), np.array([1.0, 0.0]), False)  # x_O = +x, footprint at x < 0


def test_width_of_a_square_face_tilted_by_a_degree_is_not_its_corner():
    c, sn = math.cos(math.radians(1)), math.sin(math.radians(1))

    def inside(xy):
        q = xy @ np.array([[c, -sn], [sn, c]])  # rotate by -1 deg
        return (q[:, 0] > -0.1) & (q[:, 0] < 0) & (np.abs(q[:, 1]) < 0.05)
    face = FaceSeen(_area(inside, (-0.11, -0.06), (0.01, 0.06)), 0.00065)
    width, hidden = back_support(face, _pivot_at_x0(), S)
    assert hidden == 0.0
    assert width == pytest.approx(0.1, abs=0.0005)  # the corner is 0.05 sin 1 deg = 0.9 mm further


def test_width_to_a_pointed_far_end_is_its_tip():
    def inside(xy):  # a square on its corner: tip at x = -0.1, sides at 45 deg
        return (np.abs(xy[:, 1]) < xy[:, 0] + 0.1) & (np.abs(xy[:, 1]) < 0.04)
    face = FaceSeen(_area(inside, (-0.11, -0.05), (0.0, 0.05)), 0.00065)  # the grid's mean loss at an edge
    width, _ = back_support(face, _pivot_at_x0(), S)
    assert width == pytest.approx(0.1, abs=0.001)
    assert back_support(FaceSeen(face.xy, 0.0), _pivot_at_x0(), S)[0] < 0.0985  # unextended, without a loss


def test_a_far_end_hidden_from_the_camera_gives_no_width():
    face = FaceSeen(_area(lambda xy: (xy[:, 0] > -0.1) & (np.abs(xy[:, 1]) < 0.05), (-0.11, -0.06), (0.0, 0.06)),
                    0.0, lambda xy, out: np.ones(len(xy), bool))
    width, hidden = back_support(face, _pivot_at_x0(), S)
    assert width is None and hidden == 1.0


# ---- pivot_towards -------------------------------------------------------------------------
def test_a_pivot_edge_seen_over_a_few_millimetres_is_an_error_not_a_guess():
    from fgtip.perception.errors import PerceptionError
    from fgtip.perception.footprint import pivot_towards
    rng = np.random.default_rng(0)
    front = np.column_stack([rng.normal(0.0, 3e-4, 60), rng.uniform(0.0, 0.006, 60)])  # 6 mm of the front wall
    side = np.column_stack([rng.uniform(-0.2, 0.0, 400), rng.normal(0.1, 3e-4, 400)])  # a side wall, edge-on
    with pytest.raises(PerceptionError, match="pivot edge is seen over only"):
        pivot_towards(np.vstack([front, side]), FaceSeen(np.zeros((0, 2))), np.array([1.0, 0.05]), S)


# ---- RayOcclusion ---------------------------------------------------------------------------
def _screen(x0=0.0, x1=0.02, z0=0.2, z1=0.5):
    y, z = np.meshgrid(np.arange(-0.2, 0.2, 0.004), np.arange(z0, z1, 0.004))
    pts = [np.column_stack([np.full(y.size, x), y.ravel(), z.ravel()]) for x in (x0, x1)]
    return np.vstack(pts)


def test_a_ray_through_a_screen_hides_the_face_beyond():
    rays = RayOcclusion(np.array([-0.1, 0.0, 0.9]), _screen(), 0.5)
    behind = np.array([[0.1, 0.0], [0.1, 0.05]])  # the base's edge behind the screen
    assert rays.hidden(behind, np.array([1.0, 0.0]), 0.03, 0.003).all()


def test_a_clear_ray_does_not():
    rays = RayOcclusion(np.array([0.3, 0.0, 0.9]), _screen(), 0.5)  # the camera behind: nothing in between
    assert not rays.hidden(np.array([[0.1, 0.0]]), np.array([1.0, 0.0]), 0.03, 0.003).any()
    # nor does the face's own top, just inside its edge, on the way up
    face = np.column_stack([np.random.default_rng(0).uniform(-0.1, 0.0, (2000, 2)), np.full(2000, 0.3)])
    rays = RayOcclusion(np.array([-0.1, 0.0, 0.9]), face, 0.3)
    assert not rays.hidden(np.array([[0.0, -0.05]]), np.array([1.0, 0.0]), 0.3, 0.003).any()


# ---- TableSeen ------------------------------------------------------------------------------
def test_ground_between_two_parts_is_hidden_only_where_no_table_is_seen():
    xy = np.random.default_rng(0).uniform([-0.2, -0.2], [0.2, 0.2], (40000, 2))
    table = xy[~((xy[:, 0] > -0.02) & (xy[:, 0] < 0.02))]  # a 40 mm shadow across x = 0
    seen = TableSeen(table, 0.004)
    a = np.column_stack([np.full(8, -0.025), np.linspace(-0.1, 0.1, 8)])
    assert seen.hidden_between(a, a + [0.05, 0.0]) == 1.0  # across the shadow
    assert seen.hidden_between(a - [0.1, 0.0], a - [0.05, 0.0]) == 0.0  # across seen table


# ---- footprint_face -------------------------------------------------------------------------
def _level(xy, z, n_noise=0.0015, seed=0):
    return np.column_stack([xy, z + np.random.default_rng(seed).normal(0, n_noise, len(xy))])


def test_a_low_base_plate_seen_in_part_is_the_footprint_face():
    plate = _area(lambda xy: (xy[:, 0] < -0.05) & (xy[:, 0] > -0.2), (-0.2, -0.12), (0.0, 0.12))  # its back only
    screen = _area(lambda xy: np.ones(len(xy), bool), (-0.11, -0.27), (-0.07, 0.27), 0.002)
    above = np.vstack([_level(plate, 0.03), _level(screen, 0.53, seed=1)])
    walls = np.column_stack([np.full(200, 0.0), np.linspace(-0.12, 0.12, 200)])  # the front wall, outside it
    face, level = footprint_face(above, walls, S.top_band_m, S.base_plate_m)
    assert len(face) > 0.9 * len(plate) and level == pytest.approx(0.03, abs=0.002)
    # the same face 0.1 m up (a shelf, not a plate) that the walls do not stand on is refused
    face, level = footprint_face(np.vstack([_level(plate, 0.13), _level(screen, 0.53, seed=1)]), walls,
                                 S.top_band_m, S.base_plate_m)
    assert len(face) == 0 and math.isnan(level)


# ---- self filter and registration -----------------------------------------------------------
def test_outside_capsules_cuts_a_segment_s_neighbourhood_only():
    from fgtip.perception.self_filter import outside_capsules
    pts = np.array([[0.0, 0.0, 0.5], [0.049, 0.0, 0.2], [0.051, 0.0, 0.2], [0.0, 0.0, 1.049], [0.0, 0.0, 1.06]])
    keep = outside_capsules(pts, [(np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), 0.05)])
    np.testing.assert_array_equal(keep, [False, False, True, False, True])


def test_body_capsules_follow_the_chain_to_the_tool_point():
    from core.models.irb120 import body_capsules, tool_pose
    from scenes.cameras import PARK
    T_tip = np.eye(4)
    T_tip[0, 3] = 0.133
    caps = body_capsules(PARK, T_tip)
    for (_, b, _), (a, _, _) in zip(caps, caps[1:]):
        np.testing.assert_allclose(a, b)  # one chain, no gaps
    np.testing.assert_allclose(caps[0][0], 0.0)
    np.testing.assert_allclose(caps[-1][1], tool_pose(PARK, T_tip)[:3, 3])


def test_registration_recovers_a_turn_from_a_guess_3_deg_off():
    from fgtip.perception.register import registered
    rng = np.random.default_rng(0)
    # a box's visible faces: top and two sides, 2 mm noise
    p = rng.uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.3], (20000, 3))
    face = rng.integers(0, 3, len(p))
    p[face == 0, 2], p[face == 1, 0], p[face == 2, 1] = 0.3, -0.05, -0.05
    R = Rotation.from_rotvec([0.0, math.radians(12.0), 0.0]).as_matrix()
    pivot = np.array([-0.05, 0.0, 0.0])
    now = (p - pivot) @ R.T + pivot + rng.normal(0, 0.002, p.shape)
    guess = np.eye(4)
    guess[:3, :3] = Rotation.from_rotvec([0.0, math.radians(15.0), 0.0]).as_matrix()
    guess[:3, 3] = pivot - guess[:3, :3] @ pivot
    m = registered(p, now, guess)
    assert m.fitness > 0.9
    angle = math.degrees(Rotation.from_matrix(m.now_T_rest[:3, :3]).magnitude())
    assert angle == pytest.approx(12.0, abs=0.2)
    np.testing.assert_allclose(m.now_T_rest[:3, :3] @ pivot + m.now_T_rest[:3, 3], pivot, atol=1e-3)


# ---- image borders --------------------------------------------------------------------------
def test_an_object_at_a_camera_s_image_border_is_partly_out_of_view():
    from core.interfaces import PointCloud
    from fgtip.perception.cloud import check_in_images
    from fgtip.perception.errors import PartlyOutOfViewError
    down = np.eye(4)
    down[:3, :3], down[:3, 3] = np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 1.0]  # 1 m above, looking down
    cam = PointCloud(0.0, np.zeros((0, 3)), down, "top", intrinsics=(400.0, 400.0, 424.0, 239.0), image_size=(848, 480))
    centre = np.random.default_rng(0).uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.2], (500, 3))
    check_in_images(centre, np.zeros(len(centre), int), [cam])  # in the middle of the image
    # an object reaching from the middle to the last pixel columns (u 844-847 at 1 m: x 1.050-1.057 m)
    rim = np.column_stack([np.random.default_rng(1).uniform(1.050, 1.0575, 100), np.zeros(100), np.zeros(100)])
    at_edge = np.vstack([centre, rim])
    with pytest.raises(PartlyOutOfViewError, match="runs off camera top's image"):
        check_in_images(at_edge, np.zeros(len(at_edge), int), [cam])
    blind = PointCloud(0.0, np.zeros((0, 3)), down, "old")  # no intrinsics: not checked
    check_in_images(at_edge, np.zeros(len(at_edge), int), [blind])


def test_a_camera_not_above_the_face_is_a_typed_error():
    from fgtip.perception.errors import PerceptionError
    rays = RayOcclusion(np.array([0.0, 0.0, 0.1]), _screen(), 0.5)  # below the face at 0.15 m
    with pytest.raises(PerceptionError, match="not above the footprint face"):
        rays.hidden(np.array([[0.1, 0.0]]), np.array([1.0, 0.0]), 0.15, 0.003)


def _front_of(edge_half_m: float, tilt_deg: float, step_m: float = 1e-3, seed: int = 0):
    """Front samples (v, u) [m] of a straight edge tilted by tilt_deg with 1 mm stair steps of wall
    noise, and a prism's sides receding from its corners at 60 deg."""
    rng = np.random.default_rng(seed)
    v = np.arange(-edge_half_m - 0.012, edge_half_m + 0.012, 0.002) + 0.001
    u = math.tan(math.radians(tilt_deg)) * v + step_m * np.round(rng.uniform(-0.6, 0.6, v.size))
    side = np.abs(v) > edge_half_m
    u[side] -= math.tan(math.radians(60)) * (np.abs(v[side]) - edge_half_m)
    return v, u


def test_a_straight_front_in_short_hull_pieces_has_a_support_line():
    """Issue 21's hexagonal prisms: a 53 mm near edge at 15 deg to the robot's line, its samples
    stepping by 1 mm and its sides receding - no hull edge is 30 mm long, the line is there."""
    from fgtip.perception.footprint import _support_line_slope
    v, u = _front_of(0.0265, 15.0)
    slope = _support_line_slope(v, u, PerceptionSettings())
    assert slope is not None and math.degrees(math.atan(slope)) == pytest.approx(15.0, abs=1.5)


def test_a_round_front_has_no_support_line():
    """The flashlight's 28 mm base: its front leaves a 2.4 mm band after 23 mm, under 30 mm."""
    from fgtip.perception.footprint import _support_line_slope
    a = np.radians(np.arange(-80, 81, 4))
    v, u = 0.028 * np.sin(a), 0.028 * np.cos(a)
    assert _support_line_slope(v, u, PerceptionSettings()) is None
