"""Sim depth cameras: clean geometry to sub-millimetre, the D435-like noise (SD ~ k z^2, holes at
grazing angles), seeding, and the cell layout (both cameras see the paper objects whole, the
parked arm is in neither view)."""
import itertools
import math

import numpy as np
import pybullet as pb
import pytest

from core.interfaces import region_window
from core.models import irb120 as K
from drivers.sim.camera import SimDepthCamera, look_at
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from scenes.cameras import PARK, cell_cameras
from scenes.cell import object_orientation, object_pose, place
from scenes.objects import PAPER, load_spec

pytestmark = pytest.mark.sim

BOX_AT = (0.45, 0.0, 0.0)  # {P} in {B}: the box's near face at x = 0.40


@pytest.fixture(scope="module")
def cell():
    """A parked arm and the settled box; clean renders of both cameras."""
    w = SimWorld()
    SimRobot(w, q0=PARK)
    box = place(w, load_spec("box"), *BOX_AT)
    w.step(300)
    low, top = cell_cameras(w, noise=False)
    yield {"world": w, "box": box, "base_T_box": object_pose(w, box), "low": low, "top": top,
           "low_frame": low.render(), "top_frame": top.render()}
    w.close()


def body_points(cam, frame, body):
    depth = np.where(frame.body == body, frame.depth, np.nan)
    return cam.unproject(depth)


# ---- clean geometry ------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["low", "top"])
def test_table_plane_unprojects_to_z0(cell, which):
    p = body_points(cell[which], cell[which + "_frame"], cell["world"].table)
    assert len(p) > 20000
    assert np.abs(p[:, 2]).max() < 1e-3


def test_box_top_face_at_top_height(cell):
    T = cell["base_T_box"]
    p = body_points(cell["top"], cell["top_frame"], cell["box"].body)
    top = p[p[:, 2] > T[2, 3] + 0.29]
    assert len(top) > 3000
    expected = T[2, 3] + load_spec("box").top_height
    assert abs(np.median(top[:, 2]) - expected) < 1e-3
    assert np.abs(top[:, 2] - expected).max() < 2e-3
    box_p = (top - T[:3, 3]) @ T[:3, :3]  # in {P}: inside the 0.10 m square
    assert np.abs(box_p[:, :2]).max() < 0.05 + 1e-3


def test_box_near_face_at_expected_x(cell):
    T = cell["base_T_box"]
    p = body_points(cell["low"], cell["low_frame"], cell["box"].body)
    near_x = T[0, 3] - load_spec("box").near_edge_x  # x_P points at the robot (-x_B)
    # The low camera sees the near face and the -y side face: keep the near face's points.
    face = p[(p[:, 1] > T[1, 3] - 0.045) & (p[:, 2] < T[2, 3] + 0.295)]
    assert len(face) > 3000
    assert np.abs(face[:, 0] - near_x).max() < 2e-3


def test_intrinsics_agree_with_inverse_projection_view(cell):
    """camera_p = z ((u - cx)/fx, (v - cy)/fy, 1) against inv(P V) applied to the NDC of the
    raw depth buffer (pybullet's column-major matrices); the tiny renderer samples pixel (u, v)
    at NDC (2u/W - 1, 1 - 2(v + 1)/H)."""
    cam, frame = cell["low"], cell["low_frame"]
    m = cam.model
    P = np.array(cam._projection).reshape(4, 4).T
    V = np.array(cam._view).reshape(4, 4).T
    v, u = np.nonzero(np.isfinite(frame.depth))
    z = frame.depth[v, u]
    d = (m.far_m - m.far_m * m.near_m / z) / (m.far_m - m.near_m)  # the buffer, back from z
    ndc = np.column_stack([2 * u / m.width - 1, 1 - 2 * (v + 1) / m.height, 2 * d - 1, np.ones(len(u))])
    h = ndc @ np.linalg.inv(P @ V).T
    np.testing.assert_allclose(cam.unproject(frame.depth), h[:, :3] / h[:, 3:], atol=1e-5)


def unproject_at(cam, depth, u, v):
    """The point in {B} seen at the fractional pixel (u, v): 1/z interpolated bilinearly
    (exact on a plane) from the four pixels around it."""
    u0, v0 = int(u), int(v)
    fu, fv = u - u0, v - v0
    inv_z = 1 / depth[v0:v0 + 2, u0:u0 + 2]
    z = 1 / ((1 - fv) * ((1 - fu) * inv_z[0, 0] + fu * inv_z[0, 1]) + fv * ((1 - fu) * inv_z[1, 0] + fu * inv_z[1, 1]))
    fx, fy, cx, cy = cam.intrinsics
    camera_p = z * np.array([(u - cx) / fx, (v - cy) / fy, 1.0])
    return cam.base_T_camera[:3, :3] @ camera_p + cam.base_T_camera[:3, 3]


@pytest.mark.parametrize("which, box_p", [
    ("top", (0.02, -0.03, 0.30)),  # on the top face
    ("low", (0.05, 0.02, 0.12)),  # on the near face, seen 45 deg off its normal
    ("low", (0.15, 0.03, 0.0)),  # on the table in front of the box, seen obliquely
])
def test_unprojection_of_a_point_known_in_base(cell, which, box_p):
    """A point known in {B} projects to a fractional pixel; the depth there unprojects back onto
    it (a half-pixel error in cx or cy moves it by ~1 mm on the oblique surfaces)."""
    cam, T = cell[which], cell["base_T_box"]
    base_p = T[:3, :3] @ box_p + T[:3, 3]
    u, v, _ = cam.project(base_p)[0]
    np.testing.assert_allclose(unproject_at(cam, cell[which + "_frame"].depth, u, v), base_p, atol=2e-4)


def test_capture_is_a_finite_cloud_in_base(cell):
    cam = cell["top"]
    cloud = cam.capture()
    assert cloud.points.ndim == 2 and cloud.points.shape[1] == 3 and len(cloud.points) > 100000
    assert np.isfinite(cloud.points).all()
    assert cloud.serial == "sim-top" and cloud.t == cell["world"].time
    np.testing.assert_array_equal(cloud.base_T_camera, cam.base_T_camera)


# ---- noise ---------------------------------------------------------------------------------
def down_at(world, height, seed=0, serial="sd"):
    """A camera straight down at bare table at (0.9, 0.3), height [m] above it."""
    return SimDepthCamera(world, look_at([0.9, 0.3, height], [0.9, 0.3, 0.0], [1, 0, 0]), serial, seed=seed)


def centre_patch_sd(cam):
    d = cam.render().depth[200:280, 384:464]
    assert np.isfinite(d).all()
    return float(np.std(d))


def test_depth_noise_sd_grows_with_z_squared(cell):
    sd_06 = centre_patch_sd(down_at(cell["world"], 0.6))
    assert 1e-3 < sd_06 < 3e-3
    sd_10 = centre_patch_sd(down_at(cell["world"], 1.0))
    assert sd_10 / sd_06 == pytest.approx((1.0 / 0.6) ** 2, rel=0.15)


def test_noise_off_is_clean(cell):
    d = SimDepthCamera(cell["world"], down_at(cell["world"], 0.6).base_T_camera, "sd", noise=False).render().depth
    assert np.isfinite(d).all() and np.std(d[200:280, 384:464]) < 1e-5


def test_same_seed_same_cloud_different_seed_differs(cell):
    w = cell["world"]
    a, b, c = (down_at(w, 0.6, seed=s).capture().points for s in (7, 7, 8))
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    low, top = cell_cameras(w, seed=7)  # one seed, two serials: independent streams
    n_low, n_top = low.render().depth, top.render().depth
    low_again = cell_cameras(w, seed=7)[0].render().depth
    np.testing.assert_array_equal(n_low, low_again)
    assert not np.allclose(np.nan_to_num(n_low - cell["low_frame"].depth)[:20, :20],
                           np.nan_to_num(n_top - cell["top_frame"].depth)[:20, :20])


def test_holes_at_grazing_angles(cell):
    """The low camera sees the table from 0.2 m up: beyond ~0.75 m the table is grazing."""
    w, clean = cell["world"], cell["low_frame"]
    noisy = SimDepthCamera(w, cell["low"].base_T_camera, "sim-low", seed=1).render()
    table = clean.body == w.table
    inner = table.copy()  # away from depth edges (silhouettes are holes at any angle)
    for s in (-2, 2):
        inner &= np.roll(table, s, axis=0) & np.roll(table, s, axis=1)
    rays = cell["low"]._rays @ cell["low"].base_T_camera[:3, :3].T
    angle = np.degrees(np.arccos(np.abs(rays[:, :, 2]) / np.linalg.norm(rays, axis=2)))
    steep, grazing = inner & (angle < 70), inner & (angle > 78)
    assert steep.sum() > 10000 and grazing.sum() > 1000
    assert np.isnan(noisy.depth[grazing]).mean() > 0.95
    assert np.isnan(noisy.depth[steep]).mean() < 0.02
    assert np.isfinite(clean.depth[grazing]).all()  # noise off: no holes


# ---- the cell layout -----------------------------------------------------------------------
def footprint_corners(world, name):
    """Corners of the object's AABB at yaw 0, in {P}. shape=(8, 3)."""
    obj = place(world, load_spec(name), 0.45, 0.0, 0.0)
    lo, hi = pb.getAABB(obj.body, physicsClientId=world.client)
    pb.removeBody(obj.body, physicsClientId=world.client)
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    return (corners - [0.45, 0.0, 0.0]) @ object_orientation(0.0)


@pytest.mark.parametrize("name", sorted(PAPER))
def test_both_cameras_see_each_paper_object_whole(name):
    w = SimWorld()
    corners_P = footprint_corners(w, name)
    cams = cell_cameras(w, noise=False)
    if name == "monitor":  # 0.55 m wide, 0.53 m tall, 5 kg: placed square in front of the robot
        poses = [(x, 0.0, 0.0) for x in (0.45, 0.5, 0.6)]
    else:
        poses = list(itertools.product((0.35, 0.45, 0.6), (-0.2, 0.0, 0.2), (-0.3, 0.0, 0.3)))
    for (x, y, yaw), cam in itertools.product(poses, cams):
        corners_B = corners_P @ object_orientation(yaw).T + [x, y, 0.0]
        assert cam.in_view(corners_B).all(), (cam.serial, x, y, yaw)
    w.close()


def test_rendered_monitor_is_whole_and_parked_arm_out_of_view():
    w = SimWorld()
    SimRobot(w, q0=PARK)
    monitor = place(w, load_spec("monitor"), 0.5, 0.0, 0.0)
    w.step(300)
    for cam in cell_cameras(w):
        body = cam.render().body
        assert not (body == w.robot).any(), cam.serial
        mask = body == monitor.body
        assert mask.sum() > 5000
        assert not (mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()), cam.serial
    tip = K.tool_pose(PARK, w.settings.tool.flange_T_tip())[:3, 3]
    assert not any(cam.in_view(tip[None])[0] for cam in cell_cameras(w))
    w.close()


def test_park_is_within_joint_limits():
    assert np.all((K.LOWER < PARK) & (PARK < K.UPPER))
    assert math.isclose(PARK[1] + PARK[2] + PARK[4], math.pi / 2, abs_tol=0.01)  # finger straight down


def _box_corners(w, body) -> np.ndarray:
    lo, hi = pb.getAABB(body, physicsClientId=w.client)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


@pytest.mark.parametrize("which", ["low", "top"])
def test_a_window_render_is_the_full_renders_pixels(cell, which):
    """A look renders only the object's window (an off-axis frustum): inside it the depth is
    the full render's to a few micrometres and the holes are the same pixels; outside, nothing."""
    cam, full = cell[which], cell[f"{which}_frame"]
    win = region_window(cam.base_T_camera, cam.intrinsics, (cam.model.width, cam.model.height),
                        _box_corners(cell["world"], cell["box"].body))
    u0, v0, u1, v1 = win
    assert (u1 - u0) * (v1 - v0) < 0.2 * cam.model.width * cam.model.height  # a window, not the image
    part = cam.render(win)
    a, b = full.depth[v0:v1, u0:u1], part.depth[v0:v1, u0:u1]
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b)) < 1e-5
    assert np.array_equal(full.body[v0:v1, u0:u1], part.body[v0:v1, u0:u1])
    outside = np.ones(part.depth.shape, bool)
    outside[v0 - 1:v1 + 1, u0 - 1:u1 + 1] = False  # the window and its one-pixel ring
    assert not np.isfinite(part.depth[outside]).any()


def test_window_renders_keep_the_noise_stream_of_full_renders(cell):
    """The noise is drawn for the whole image whatever the window: a camera that rendered a
    window sees, in its next full render, the noise of one that rendered the whole image."""
    w = cell["world"]
    a, b = (cell_cameras(w, seed=4, noise=True)[0] for _ in range(2))
    win = region_window(a.base_T_camera, a.intrinsics, (a.model.width, a.model.height), _box_corners(w, cell["box"].body))
    first_a, first_b = a.render(), b.render(win)
    u0, v0, u1, v1 = win
    inner = (slice(v0, v1), slice(u0, u1))
    assert np.array_equal(np.isnan(first_a.depth[inner]), np.isnan(first_b.depth[inner]))
    assert np.nanmax(np.abs(first_a.depth[inner] - first_b.depth[inner])) < 1e-5
    np.testing.assert_array_equal(a.render().depth, b.render().depth)
