"""Perception (issue 4): geometry from the sim cell's two noisy depth clouds against the scene's
truth, what it says when the cameras cannot see a part, and the typed errors on bad clouds."""
import numpy as np
import pytest

from core.interfaces import PointCloud
from fgtip.bench.perception import errors, random_poses
from fgtip.perception.errors import EmptyCloudError, NoObjectError, ObjectsTouchingError, PartlyOutOfViewError
from fgtip.perception.pipeline import perceive
from scenes.objects import load_spec

pytestmark = pytest.mark.sim

CI_POSES = 2  # per object; FGTIP_FULL=1 runs ten (the bench's five and five more)
CASES = [(name, i) for name in ("box", "flashlight", "heart", "monitor") for i in range(10)]


def _case(name, i):
    marks = [pytest.mark.slow] if i >= CI_POSES else []
    return pytest.param(name, i, marks=marks, id=f"{name}-{i}")


@pytest.fixture(scope="module")
def captured():
    from scenes.show import capture_scene
    cache = {}

    def get(name, i):
        if (name, i) not in cache:
            pose = random_poses(name, 10, 0)[i]
            spec = load_spec(name)
            clouds = [c for _, _, c in capture_scene(spec, pose, i, True)]
            cache[(name, i)] = (spec, pose, perceive(clouds))
        return cache[(name, i)]
    return get


@pytest.mark.parametrize("name,i", [_case(*c) for c in CASES])
def test_pivot_axis_and_top_height(captured, name, i):
    spec, pose, p = captured(name, i)
    e = errors(p, spec, pose)
    assert e["pivot_mm"] <= 4.0 and e["axis_deg"] <= 2.0 and abs(e["top_height_mm"]) <= 2.0, e
    assert p.round_footprint == (name == "flashlight")
    a = np.array([c.a for c in p.press_candidates])
    assert len(a) > 0 and np.all(np.diff(a) > 0)  # ordered by distance to the edge
    assert a[0] >= 0.010  # the fingertip (10 mm) does not hang over the edge
    for c in p.press_candidates:  # on the top face, a from the pivot edge along -x_O
        assert abs(c.h - spec.top_height) < 0.003 and abs(c.point[2] - c.h) < 1e-3  # h: above the fitted table
        assert abs(-(c.point - p.pivot_point) @ p.x_O - c.a) < 1e-3
    assert abs(errors(p, spec, pose)["x_c_prior_z"]) < 2.0  # the planar prior covers the truth
    np.testing.assert_allclose(p.push_direction, -p.x_O, atol=2e-3)  # into the object, along the table (level to 1e-3)
    assert 0.005 < p.push_point[2] < 0.03


@pytest.mark.parametrize("name,i", [_case(*c) for c in CASES])
def test_width(captured, name, i):
    spec, pose, p = captured(name, i)
    assert abs(errors(p, spec, pose)["width_mm"]) <= 3.0


def _monitor_at(x, yaw_deg):
    import math

    from scenes.show import capture_scene
    spec, pose = load_spec("monitor"), (x, 0.0, math.radians(yaw_deg))
    return spec, pose, [c for _, _, c in capture_scene(spec, pose, 1, True)]


def test_a_base_seen_apart_beyond_its_screens_shadow_is_one_object():
    spec, pose, clouds = _monitor_at(0.50, 30)  # the base's back is a cluster of its own, 35 mm behind
    p = perceive(clouds)
    e = errors(p, spec, pose)
    assert abs(e["width_mm"]) <= 3.0 and e["pivot_mm"] <= 2.0, e


def test_a_far_side_hidden_behind_the_screen_gives_no_width():
    spec, pose, clouds = _monitor_at(0.57, 0)
    p = perceive(clouds)
    assert p.width is None and any("far side is hidden" in n for n in p.notes), p.notes
    assert p.to_json()["width"] is None
    assert errors(p, spec, pose)["pivot_mm"] <= 2.0  # the front is still seen
    assert abs(errors(p, spec, pose)["x_c_prior_z"]) < 2.0


def test_a_screen_running_off_the_overhead_image_is_partly_out_of_view():
    _, _, clouds = _monitor_at(0.45, -30)  # its wing passes the image's near edge at 0.5 m up
    with pytest.raises(PartlyOutOfViewError, match="runs off camera sim-top's image"):
        perceive(clouds)


def test_pivot_median_per_object_over_the_ci_poses(captured):
    for name in ("box", "flashlight", "heart", "monitor"):
        errs = []
        for i in range(CI_POSES):
            spec, pose, p = captured(name, i)
            errs.append(errors(p, spec, pose)["pivot_mm"])
        assert np.median(errs) <= 2.0, (name, errs)


# ---- bad clouds (synthetic, no rendering) ---------------------------------------------------
def _table(rng, n=30000):
    xy = rng.uniform([0.22, -0.33], [0.83, 0.33], size=(n, 2))
    return np.column_stack([xy, rng.normal(0, 0.001, n)])


def _box_points(rng, lo, hi, n=8000):
    """Points on the faces of an axis-aligned box (lo, hi corners) that cameras would see."""
    p = rng.uniform(lo, hi, size=(n, 3))
    face = rng.integers(0, 4, n)
    p[face == 0, 2] = hi[2]  # top
    p[face == 1, 0] = lo[0]  # the face towards the robot
    p[face == 2, 1] = lo[1]
    p[face == 3, 1] = hi[1]
    return p


def _clouds(points):
    top = np.eye(4)
    top[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking down
    half = len(points) // 2
    return [PointCloud(0.0, points[:half], np.eye(4), "low"), PointCloud(0.0, points[half:], top, "top")]


def test_empty_and_all_nan_clouds_are_typed_errors():
    with pytest.raises(EmptyCloudError, match="low"):
        perceive([PointCloud(0.0, np.zeros((0, 3)), np.eye(4), "low")])
    with pytest.raises(EmptyCloudError, match="every pixel NaN"):
        perceive([PointCloud(0.0, np.full((1000, 3), np.nan), np.eye(4), "low")])
    with pytest.raises(EmptyCloudError, match="no camera"):
        perceive([])


def test_an_empty_table_has_no_object():
    rng = np.random.default_rng(0)
    with pytest.raises(NoObjectError, match="nothing stands"):
        perceive(_clouds(_table(rng)))


def test_an_object_at_the_workspace_edge_is_partly_out_of_view():
    rng = np.random.default_rng(1)
    pts = np.vstack([_table(rng), _box_points(rng, np.array([0.40, 0.28, 0.0]), np.array([0.50, 0.38, 0.2]))])
    with pytest.raises(PartlyOutOfViewError, match="edge of the cameras' workspace"):
        perceive(_clouds(rng.permutation(pts)))


def test_two_objects_touching_are_refused():
    rng = np.random.default_rng(2)
    a = _box_points(rng, np.array([0.40, -0.10, 0.0]), np.array([0.50, 0.0, 0.30]))
    b = _box_points(rng, np.array([0.42, 0.0, 0.0]), np.array([0.52, 0.10, 0.20]))
    with pytest.raises(ObjectsTouchingError, match="touches another"):
        perceive(_clouds(rng.permutation(np.vstack([_table(rng), a, b]))))
