"""A D435-like depth camera over pybullet (docs/sim-cell.md, "Cameras").

The camera frame {C} is the optical frame of RealSense and OpenCV: x right, y down, z along the
optical axis; `base_T_camera` maps {C} to {B}. Pixel (u, v) is column u, row v from the top-left,
its centre at integer coordinates, so camera_p = z ((u - cx)/fx, (v - cy)/fy, 1) (`intrinsics`).

pybullet renders with OpenGL conventions (camera looking along -z, y up, column-major matrices,
a non-linear depth buffer d in [0, 1]); the metric depth along the optical axis is
z = f n / (f - (f - n) d).

Noise (the D435's stereo matcher, roughly): depth noise along the ray with SD k z^2, and holes
(NaN) where the ray meets the surface at a grazing angle - which includes every depth edge, where
the surface normal estimated from depth gradients is perpendicular to the ray."""
from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from core.interfaces import DepthCamera, PointCloud, project_pinhole, region_window
from drivers.errors import DriverError
from drivers.sim.world import SimWorld

# OpenGL's camera frame (x right, y up, looking along -z) from the optical frame {C}.
CAMERA_T_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class DepthNoise:
    """enabled False gives the clean rendered depth: no noise, no holes."""

    enabled: bool = True
    sd_per_m2: float = 0.0055  # depth SD = k z^2 [m]: 2.0 mm at 0.6 m, 5.5 mm at 1 m
    grazing_deg: float = 75.0  # holes where ray and surface normal are further apart than this


@dataclass(frozen=True)
class DepthModel:
    """D435 depth stream at 848x480: 87 x 58 deg nominal FOV. Square pixels with the vertical
    FOV 58 deg give a horizontal FOV of 88.8 deg."""

    width: int = 848
    height: int = 480
    vfov_deg: float = 58.0
    near_m: float = 0.1  # clip planes around the D435's useful 0.2-2 m
    far_m: float = 3.0

    @property
    def fy(self) -> float:
        return self.height / 2 / math.tan(math.radians(self.vfov_deg) / 2)


@dataclass(frozen=True)
class Frame:
    """One render: colour, metric depth (NaN: no return) and pybullet's body id per pixel."""

    t: float  # [s] world time
    rgb: np.ndarray  # shape=(H, W, 3) uint8
    depth: np.ndarray  # shape=(H, W) [m] along the optical axis, NaN in holes
    body: np.ndarray  # shape=(H, W) int, pybullet body unique id, -1 for none


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """base_T_camera (4x4) of a camera at eye [m] looking at target, image up towards up."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise DriverError("camera pose: up vector parallel to the viewing direction")
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])  # y = z x x points down the image
    T[:3, 3] = eye
    return T


def gl_view_matrix(base_T_camera: np.ndarray) -> list[float]:
    """pybullet's viewMatrix: {B} -> OpenGL camera, 16 floats column-major."""
    gl_T_base = np.linalg.inv(base_T_camera @ CAMERA_T_GL)
    return gl_T_base.T.reshape(-1).tolist()


def metric_depth(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Depth along the optical axis [m] from the depth buffer d in [0, 1]. shape as buffer."""
    return far * near / (far - (far - near) * buffer)


class SimDepthCamera(DepthCamera):
    def __init__(self, world: SimWorld, base_T_camera: np.ndarray, serial: str, seed: int = 0,
                 noise: DepthNoise | bool = True, model: DepthModel = DepthModel()):
        """base_T_camera: the optical frame {C} in {B} (4x4, see look_at); noise: settings, or
        True / False for the defaults / clean depth. The noise stream is seeded by (seed,
        serial): the same seed, serial and sequence of renders give the same numbers, and two
        cameras given one seed still see independent noise."""
        if isinstance(noise, bool):
            noise = DepthNoise(enabled=noise)
        self.world, self.serial, self.noise, self.model = world, serial, noise, model
        self.base_T_camera = np.array(base_T_camera, float)
        self._view = gl_view_matrix(self.base_T_camera)
        self._projection = pb.computeProjectionMatrixFOV(model.vfov_deg, model.width / model.height,
                                                         model.near_m, model.far_m,
                                                         physicsClientId=world.client)
        self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(serial.encode()),)))
        self._rays = self._pixel_rays()

    @property
    def intrinsics(self) -> tuple[float, float, float, float]:
        """(fx, fy, cx, cy) [pixels], pixel centres at integer coordinates. The tiny renderer
        samples pixel (u, v) at NDC (2u/W - 1, 1 - 2(v + 1)/H) (measured: the table plane then
        unprojects to |z| < 1e-6 m), so the principal point is (W/2, H/2 - 1), not the centre."""
        m = self.model
        return m.fy, m.fy, m.width / 2, m.height / 2 - 1

    def _pixel_rays(self) -> np.ndarray:
        """camera_p / z for every pixel: ((u - cx)/fx, (v - cy)/fy, 1). shape=(H, W, 3)."""
        fx, fy, cx, cy = self.intrinsics
        v, u = np.mgrid[0:self.model.height, 0:self.model.width]
        return np.dstack([(u - cx) / fx, (v - cy) / fy, np.ones(u.shape)])

    # ---- rendering ---------------------------------------------------------------------
    def _window_projection(self, u0: int, v0: int, u1: int, v1: int) -> list[float]:
        """The off-axis frustum whose render is pixels [u0, u1) x [v0, v1) of the full image: the
        full frustum's pixel pitch at the near plane, shifted (the tiny renderer samples a
        window's pixels where it samples the full image's)."""
        m = self.model
        top = m.near_m * math.tan(math.radians(m.vfov_deg) / 2)
        right = top * m.width / m.height
        du, dv = 2 * right / m.width, 2 * top / m.height
        left_w, top_w = -right + u0 * du, top - v0 * dv
        return pb.computeProjectionMatrix(left_w, left_w + (u1 - u0) * du, top_w - (v1 - v0) * dv, top_w,
                                          m.near_m, m.far_m, physicsClientId=self.world.client)

    def render(self, window: tuple[int, int, int, int] | None = None) -> Frame:
        """Render the world now (it is not stepped); depth carries the noise and holes. window:
        (u0, v0, u1, v1) renders only those pixels (a look's region: core.interfaces.region_window);
        the frame keeps the full image's shape with no return (NaN depth, body -1) outside,
        and its pixels inside are the full render's, noise included: the noise is drawn for
        the whole image either way, so a sequence of renders gets the same noise whatever
        their windows."""
        m = self.model
        u0, v0, u1, v1 = window or (0, 0, m.width, m.height)
        if window is None:
            w, h, projection = m.width, m.height, self._projection
        else:
            # one pixel more on each side: the grazing test's central differences at the
            # window's border (that extra ring itself comes out as holes)
            u0, v0, u1, v1 = max(u0 - 1, 0), max(v0 - 1, 0), min(u1 + 1, m.width), min(v1 + 1, m.height)
            w, h, projection = u1 - u0, v1 - v0, self._window_projection(u0, v0, u1, v1)
        _, _, rgba, buffer, seg = pb.getCameraImage(
            w, h, self._view, projection, lightDirection=[0.4, -0.3, 1.0],
            renderer=pb.ER_TINY_RENDERER, physicsClientId=self.world.client)
        buffer = np.asarray(buffer, float).reshape(h, w)
        part = metric_depth(buffer, m.near_m, m.far_m)
        part[buffer >= 1.0 - 1e-6] = np.nan  # nothing in front of the far plane
        depth = np.full((m.height, m.width), np.nan)
        depth[v0:v1, u0:u1] = part
        rgb = np.zeros((m.height, m.width, 3), np.uint8)
        rgb[v0:v1, u0:u1] = np.asarray(rgba, np.uint8).reshape(h, w, 4)[:, :, :3]
        body = np.full((m.height, m.width), -1, int)
        body[v0:v1, u0:u1] = np.asarray(seg, int).reshape(h, w)
        if self.noise.enabled:
            depth = self._noisy(depth, (u0, v0, u1, v1))
        return Frame(self.world.time, rgb, depth, body)

    def _noisy(self, depth: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
        """Holes at grazing angles (from the clean depth), then noise along each ray; only the
        window's pixels are computed, but the noise is drawn for the whole image."""
        u0, v0, u1, v1 = window
        noise = self._rng.standard_normal(depth.shape)  # z scales the ray: noise along it
        out = depth.copy()
        part = out[v0:v1, u0:u1]
        part[self._grazing(depth[v0:v1, u0:u1], self._rays[v0:v1, u0:u1])] = np.nan
        part += self.noise.sd_per_m2 * part ** 2 * noise[v0:v1, u0:u1]
        return out

    def _grazing(self, depth: np.ndarray, rays: np.ndarray) -> np.ndarray:
        """Pixels whose surface normal, from the depth gradients, is more than grazing_deg from
        the ray. shape=(H, W) bool; the one-pixel border (no central difference) counts as a hole.

        With ray r = (a, b, 1), a = (u - cx)/fx, b = (v - cy)/fy, the surface z(u, v) has the
        normal n ~ (-g_u, -g_v, a g_u + b g_v + z), g_u = fx dz/du, g_v = fy dz/dv, and n.r = z:
        cos = z / (|n| |r|) without forming the 3-D points."""
        fx, fy, _, _ = self.intrinsics
        z = depth[1:-1, 1:-1]
        g_u = fx * (depth[1:-1, 2:] - depth[1:-1, :-2]) / 2
        g_v = fy * (depth[2:, 1:-1] - depth[:-2, 1:-1]) / 2
        a, b = rays[1:-1, 1:-1, 0], rays[1:-1, 1:-1, 1]
        n_norm = np.sqrt(g_u ** 2 + g_v ** 2 + (a * g_u + b * g_v + z) ** 2)
        cos = z / (n_norm * np.sqrt(a ** 2 + b ** 2 + 1))
        grazing = np.ones(depth.shape, bool)
        grazing[1:-1, 1:-1] = ~(cos >= math.cos(math.radians(self.noise.grazing_deg)))  # NaN: hole
        return grazing

    # ---- geometry ----------------------------------------------------------------------
    def unproject(self, depth: np.ndarray) -> np.ndarray:
        """Points in {B} of every pixel with a finite depth [m], row by row. shape=(N, 3)."""
        ok = np.isfinite(depth)
        camera_p = self._rays[ok] * depth[ok][:, None]
        return camera_p @ self.base_T_camera[:3, :3].T + self.base_T_camera[:3, 3]

    def project(self, base_p: np.ndarray) -> np.ndarray:
        """Pixel coordinates and depth (u, v, z) of points in {B}. shape=(N, 3) -> (N, 3)."""
        return project_pinhole(self.base_T_camera, self.intrinsics, base_p)

    def in_view(self, base_p: np.ndarray) -> np.ndarray:
        """Whether each point of shape=(N, 3) falls inside the image within the clip range."""
        u, v, z = self.project(base_p).T
        m = self.model
        return (z > m.near_m) & (z < m.far_m) & (u >= 0) & (u <= m.width - 1) & (v >= 0) & (v <= m.height - 1)

    def cloud(self, frame: Frame) -> PointCloud:
        """The frame's finite depth as a PointCloud in {B}."""
        return PointCloud(t=frame.t, points=self.unproject(frame.depth), base_T_camera=self.base_T_camera.copy(),
                          serial=self.serial, intrinsics=self.intrinsics, image_size=(self.model.width, self.model.height))

    def capture(self, region_B: np.ndarray | None = None) -> PointCloud:
        if region_B is None:
            return self.cloud(self.render())
        window = region_window(self.base_T_camera, self.intrinsics, (self.model.width, self.model.height), region_B)
        if window is None:  # nothing of it in view: an empty cloud, as an empty render gives
            window = (0, 0, 1, 1)
        return self.cloud(self.render(window))
