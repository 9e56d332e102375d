"""RealSense driver: deprojection against librealsense's own rs2_deproject_pixel_to_point, the
depth units, the TCP wire format (round trip, fuzzed decoding, a misbehaving peer), a missing
device, and the emulated cameras end to end: the cloud over TCP equals the sim camera's own
within the depth quantisation."""
import socket
import struct
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.errors import DriverError, SensorTimeoutError
from drivers.realsense import (
    DepthFrame,
    FrameError,
    Intrinsics,
    IntrinsicsError,
    RealSenseCamera,
    RealSenseSource,
    TcpFrameSource,
    decode_frame,
    deproject,
    depth_to_metres,
    encode_frame,
    metres_to_depth,
    to_base,
)
from drivers.realsense.deproject import deproject_pixels
from drivers.realsense.frames import HEADER, MAGIC, REQUEST, VERSION
from scenes.emulate.camera_server import CameraServer

pytestmark = pytest.mark.sim

rs = pytest.importorskip("pyrealsense2")

# D435-like streams: depth (brown_conrady, zero coefficients, as the device reports it), colour
# with inverse Brown-Conrady coefficients, and stronger synthetic distortions of both models.
INTRINSICS = [
    Intrinsics(848, 480, 421.3, 421.3, 424.0, 239.0, "none"),
    Intrinsics(848, 480, 427.1, 427.1, 425.6, 236.9, "brown_conrady"),
    Intrinsics(1280, 720, 912.4, 911.8, 641.2, 362.7, "inverse_brown_conrady", (0.08, -0.19, 0.001, -0.0007, 0.05)),
    Intrinsics(640, 480, 615.3, 616.1, 321.7, 243.2, "inverse_brown_conrady", (-0.12, 0.25, 0.004, 0.003, -0.09)),
    Intrinsics(848, 480, 600.0, 605.0, 430.0, 230.0, "brown_conrady", (0.12, -0.25, 0.002, -0.0015, 0.09)),
    Intrinsics(424, 240, 210.0, 212.0, 200.0, 125.0, "brown_conrady", (-0.3, 0.1, -0.003, 0.002, 0.0)),
]


def rs_intrinsics(intr: Intrinsics):
    r = rs.intrinsics()
    r.width, r.height, r.fx, r.fy, r.ppx, r.ppy = intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy
    r.model = getattr(rs.distortion, intr.model)
    r.coeffs = list(intr.coeffs)
    return r


def rs_deproject(intr: Intrinsics, u, v, z) -> np.ndarray:
    r = rs_intrinsics(intr)
    return np.array([rs.rs2_deproject_pixel_to_point(r, [float(a), float(b)], float(d)) for a, b, d in zip(u, v, z)])


# ---- deprojection --------------------------------------------------------------------------
@pytest.mark.parametrize("intr", INTRINSICS, ids=lambda i: f"{i.model}-{i.width}")
def test_deproject_pixels_matches_librealsense(intr):
    rng = np.random.default_rng(7)
    n = 3000
    u = rng.uniform(0, intr.width - 1, n)
    v = rng.uniform(0, intr.height - 1, n)
    z = rng.uniform(0.1, 6.0, n)
    mine, ref = deproject_pixels(u, v, z, intr), rs_deproject(intr, u, v, z)
    # librealsense computes in float32: ~1e-7 relative
    assert np.all(np.abs(mine - ref) <= 1e-6 * z[:, None] + 1e-9)


@pytest.mark.parametrize("intr", INTRINSICS[2:4], ids=lambda i: f"{i.model}-{i.width}")
def test_deproject_image_is_row_major_and_skips_holes(intr):
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.2, 3.0, (intr.height, intr.width))
    depth[rng.random(depth.shape) < 0.2] = np.nan
    depth[rng.random(depth.shape) < 0.05] = 0.0  # not a point either
    depth[0, 0] = -1.0
    camera_p = deproject(depth, intr)
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    assert camera_p.shape == (len(u), 3)
    pick = rng.choice(len(u), 2000, replace=False)
    ref = rs_deproject(intr, u[pick], v[pick], depth[v[pick], u[pick]])
    assert np.all(np.abs(camera_p[pick] - ref) <= 1e-6 * ref[:, 2:] + 1e-9)
    np.testing.assert_array_equal(camera_p[:, 2], depth[v, u])


def test_undistortion_inverts_forward_brown_conrady():
    """The brown_conrady fixed point is the inverse of the forward model (projection)."""
    intr = INTRINSICS[4]
    k1, k2, p1, p2, k3 = intr.coeffs
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.5, 0.5, (2, 500))
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + 2 * p2 * x * y + p1 * (r2 + 2 * y * y)
    p = deproject_pixels(xd * intr.fx + intr.ppx, yd * intr.fy + intr.ppy, np.ones(500), intr)
    np.testing.assert_allclose(p[:, :2], np.column_stack([x, y]), atol=1e-6)


def test_intrinsics_are_checked():
    with pytest.raises(IntrinsicsError, match="fx"):
        Intrinsics(10, 10, float("nan"), 1.0, 5.0, 5.0)
    with pytest.raises(IntrinsicsError, match="model"):
        Intrinsics(10, 10, 1.0, 1.0, 5.0, 5.0, "fisheye")
    with pytest.raises(IntrinsicsError, match="coeffs"):
        Intrinsics(10, 10, 1.0, 1.0, 5.0, 5.0, "none", (0.0, 0.0))
    with pytest.raises(IntrinsicsError, match="width"):
        deproject(np.ones((10, 11)), Intrinsics(10, 10, 1.0, 1.0, 5.0, 5.0))
    with pytest.raises(IntrinsicsError, match="kannala_brandt4"):
        deproject(np.ones((10, 10)), Intrinsics(10, 10, 1.0, 1.0, 5.0, 5.0, "kannala_brandt4"))


def test_depth_units():
    raw = np.array([[0, 1, 1000], [65535, 0, 20]], np.uint16)
    m = depth_to_metres(raw, 1e-3)
    np.testing.assert_array_equal(np.isnan(m), raw == 0)
    np.testing.assert_allclose(m[raw > 0], raw[raw > 0] * 1e-3)
    depth = np.array([[np.nan, 0.0, -1.0, 0.12344, 6.5535, 6.6, np.inf, 4e-5]])
    np.testing.assert_array_equal(metres_to_depth(depth, 1e-4), [[0, 0, 0, 1234, 65535, 0, 0, 0]])


def test_to_base():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(to_base(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]), T), [[1, 3, 3], [1, 2, 5]])


# ---- wire format ---------------------------------------------------------------------------
def small_frame(serial="cam-1", w=6, h=4, seed=0) -> DepthFrame:
    rng = np.random.default_rng(seed)
    intr = Intrinsics(w, h, 5.5, 5.25, 2.5, 1.5, "inverse_brown_conrady", (0.1, -0.2, 0.001, 0.002, 0.03))
    return DepthFrame(12.345, rng.integers(0, 65536, (h, w), dtype=np.uint16), 1e-3, intr, serial)


def test_encode_decode_round_trip():
    f = small_frame()
    buf = encode_frame(f)
    assert len(buf) == HEADER.size + 2 * 6 * 4
    g = decode_frame(buf)
    assert (g.t, g.depth_scale, g.intrinsics, g.serial) == (f.t, f.depth_scale, f.intrinsics, f.serial)
    assert g.depth.dtype == np.uint16 and g.depth.flags.writeable
    np.testing.assert_array_equal(g.depth, f.depth)


@pytest.mark.parametrize("mutate, match", [
    (lambda b: b[:10], "shorter"),
    (lambda b: b"XXXX" + b[4:], "magic"),
    (lambda b: b[:-1], "payload"),
    (lambda b: b + b"\0", "payload"),
    (lambda b: b[:4] + struct.pack(">H", 9) + b[6:], "version"),
    (lambda b: b[:6] + struct.pack(">H", 5000) + b[8:], "size"),
    (lambda b: b[:10] + bytes([17]) + b[11:], "model"),
    (lambda b: b[:43] + struct.pack(">d", float("nan")) + b[51:], "non-finite"),
    (lambda b: b[:51] + struct.pack(">d", -1.0) + b[59:], "depth_scale"),
    (lambda b: b[:59] + struct.pack(">d", 0.0) + b[67:], "fx"),
])
def test_decode_rejects(mutate, match):
    with pytest.raises(FrameError, match=match):
        decode_frame(mutate(encode_frame(small_frame())))


def decodes_or_frame_error(buf: bytes) -> None:
    try:
        f = decode_frame(buf)
    except FrameError as e:
        assert "\n" not in str(e)
        return
    assert isinstance(f, DepthFrame)
    assert f.depth.shape == (f.intrinsics.height, f.intrinsics.width) and f.depth.dtype == np.uint16


@settings(deadline=None, max_examples=200)
@given(st.binary(max_size=400))
def test_decode_fuzz_random_bytes(buf):
    decodes_or_frame_error(buf)
    decodes_or_frame_error(MAGIC + struct.pack(">H", VERSION) + buf)  # past the magic


@settings(deadline=None, max_examples=200)
@given(st.data())
def test_decode_fuzz_mutated_frames(data):
    buf = bytearray(encode_frame(small_frame(w=data.draw(st.integers(1, 8)), h=data.draw(st.integers(1, 8)))))
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["set", "truncate", "append", "insert"]))
        if op == "set" and buf:
            buf[data.draw(st.integers(0, len(buf) - 1))] = data.draw(st.integers(0, 255))
        elif op == "truncate":
            del buf[data.draw(st.integers(0, len(buf))):]
        elif op == "append":
            buf += data.draw(st.binary(max_size=20))
        elif op == "insert":
            i = data.draw(st.integers(0, len(buf)))
            buf[i:i] = data.draw(st.binary(min_size=1, max_size=8))
    decodes_or_frame_error(bytes(buf))


# ---- sources without a camera ---------------------------------------------------------------
def test_realsense_source_without_the_device_names_the_serial():
    with pytest.raises(DriverError, match="1234"):
        RealSenseSource("1234")


class FakePeer:
    """A TCP peer that answers every 4-byte request with reply() (None: stays silent)."""

    def __init__(self, reply):
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.port = self.listener.getsockname()[1]
        self.reply = reply
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        try:
            conn, _ = self.listener.accept()
            with conn:
                while conn.recv(4):
                    answer = self.reply()
                    if answer is not None:
                        conn.sendall(answer)
        except OSError:
            pass

    def close(self):
        self.listener.close()


def test_tcp_source_connection_refused_names_the_serial():
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(DriverError, match="cam-x"):
        TcpFrameSource("127.0.0.1", port, "cam-x", timeout_s=1.0).frame()


@pytest.mark.parametrize("reply, error, match", [
    (lambda: None, SensorTimeoutError, "cam-1.*within"),
    (lambda: b"garbage" * 40, FrameError, "magic"),
    (lambda: encode_frame(small_frame("other")), FrameError, "other"),
    (lambda: encode_frame(small_frame())[:HEADER.size + 5], SensorTimeoutError, "cam-1"),
])
def test_tcp_source_bad_peer(reply, error, match):
    peer = FakePeer(reply)
    source = TcpFrameSource("127.0.0.1", peer.port, "cam-1", timeout_s=0.3)
    try:
        t0 = time.monotonic()
        with pytest.raises(error, match=match):
            source.frame()
        assert time.monotonic() - t0 < 2.0
    finally:
        source.close()
        peer.close()


def test_tcp_source_reads_a_good_peer():
    f = small_frame()
    peer = FakePeer(lambda: encode_frame(f))
    source = TcpFrameSource("127.0.0.1", peer.port, "cam-1", timeout_s=1.0)
    try:
        for _ in range(3):  # several requests on one connection
            np.testing.assert_array_equal(source.frame().depth, f.depth)
    finally:
        source.close()
        peer.close()


# ---- the emulated cameras end to end ---------------------------------------------------------
@pytest.fixture(scope="module")
def emulated():
    from drivers.sim.world import SimWorld
    from scenes.cameras import cell_cameras
    from scenes.cell import place
    from scenes.objects import load_spec

    world = SimWorld()
    servers, sources = [], []
    try:
        place(world, load_spec("box"), 0.45, 0.0, 0.0)
        world.step(300)
        lock = threading.Lock()
        sims = cell_cameras(world, noise=False)
        servers = [CameraServer(cam, lock) for cam in sims]
        sources = [TcpFrameSource("127.0.0.1", s.port, cam.serial, timeout_s=20.0) for s, cam in zip(servers, sims)]
        cameras = [RealSenseCamera(src, cam.base_T_camera, cam.serial) for src, cam in zip(sources, sims)]
        yield {"world": world, "lock": lock, "sims": sims, "servers": servers, "cameras": cameras}
    finally:
        for src in sources:
            src.close()
        for s in servers:
            s.close()
        world.close()


def test_emulated_cloud_equals_sim_cloud(emulated):
    for sim, cam in zip(emulated["sims"], emulated["cameras"]):
        with emulated["lock"]:
            ref = sim.capture()
        cloud = cam.capture()
        assert cloud.serial == sim.serial and cloud.t == ref.t
        assert cloud.intrinsics == ref.intrinsics and cloud.image_size == ref.image_size
        np.testing.assert_array_equal(cloud.base_T_camera, ref.base_T_camera)
        assert cloud.points.shape == ref.points.shape and len(ref.points) > 100_000
        assert np.sum(ref.points[:, 2] > 0.05) > 1000  # the box is in view, not just the table
        # a depth error dz moves a point along its ray by dz |(x, y, 1)|, and |dz| <= scale / 2
        camera_T_base = np.linalg.inv(ref.base_T_camera)
        camera_p = ref.points @ camera_T_base[:3, :3].T + camera_T_base[:3, 3]
        ray = np.linalg.norm(camera_p, axis=1) / camera_p[:, 2]
        err = np.linalg.norm(cloud.points - ref.points, axis=1)
        assert np.all(err <= 0.5e-4 * ray + 1e-9), err.max()


def test_server_survives_bad_clients(emulated):
    server, cam = emulated["servers"][1], emulated["cameras"][1]
    bogus = socket.create_connection(("127.0.0.1", server.port), timeout=5.0)
    bogus.sendall(b"HELO")
    assert bogus.recv(1) == b""  # the server hung up on it
    bogus.close()
    half = socket.create_connection(("127.0.0.1", server.port), timeout=5.0)
    half.sendall(REQUEST[:2])  # and walks away mid-request
    half.close()
    served = server.served
    cloud = cam.capture()
    assert len(cloud.points) > 100_000 and server.served == served + 1
