"""Depth image -> points, as librealsense does it (pure numpy; no pyrealsense2 needed).

Pixel (u, v) is column u, row v, its centre at integer coordinates; the camera frame {C} is the
optical frame (x right, y down, z along the optical axis), as in drivers/sim/camera.py. A pixel
with depth z [m] along the axis deprojects to z (x, y, 1), where (x, y) are the undistorted
normalised coordinates of ((u - ppx)/fx, (v - ppy)/fy) under the stream's distortion model -
the semantics of librealsense's rs2_deproject_pixel_to_point (2.5x):

- "none": no distortion.
- "brown_conrady" (the D435's depth stream, coefficients zero): the forward Brown-Conrady model
  x_d = x r(x) + t(x), r = 1 + k1 r^2 + k2 r^4 + k3 r^6, t the tangential term in p1, p2, is
  inverted by 10 fixed-point steps x <- (x_d - t(x)) / r(x).
- "inverse_brown_conrady" (the D435's colour stream, hence depth aligned to colour; its
  coefficients are usually zero on a D435, which makes it the pinhole): the same
  10 steps, with the tangential term evaluated at x r(x), as librealsense does.
- "modified_brown_conrady", "kannala_brandt4", "ftheta" are valid models, but this module does
  not deproject them (no D435 stream uses them): deproject raises IntrinsicsError.

coeffs are librealsense's order (k1, k2, p1, p2, k3)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.errors import DriverError

MODELS = ("none", "modified_brown_conrady", "inverse_brown_conrady", "ftheta", "brown_conrady",
          "kannala_brandt4")
DEPROJECTABLE = ("none", "brown_conrady", "inverse_brown_conrady")
UNDISTORT_STEPS = 10  # librealsense's fixed count ("determined empirically" there)


class IntrinsicsError(DriverError):
    """Intrinsics that are invalid, or that do not fit the image they are applied to."""


@dataclass(frozen=True)
class Intrinsics:
    """A stream's intrinsics (librealsense's rs2_intrinsics). width, height [px]; fx, fy focal
    lengths [px]; ppx, ppy principal point [px]; coeffs shape=(5,) (k1, k2, p1, p2, k3)."""

    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    model: str = "none"
    coeffs: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        # normalise types so that frames compare equal whatever built them (numpy scalars, lists)
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 < value <= 65535:
                raise IntrinsicsError(f"intrinsics {name}: {value!r} is not a pixel count in 1..65535")
            object.__setattr__(self, name, int(value))
        for name in ("fx", "fy", "ppx", "ppy"):
            try:
                value = float(getattr(self, name))
            except (TypeError, ValueError):
                raise IntrinsicsError(f"intrinsics {name}: {getattr(self, name)!r} is not a number") from None
            if not math.isfinite(value) or (name in ("fx", "fy") and value <= 0):
                raise IntrinsicsError(f"intrinsics {name}: {value!r} must be finite{' and > 0' if name[0] == 'f' else ''}")
            object.__setattr__(self, name, value)
        if self.model not in MODELS:
            raise IntrinsicsError(f"intrinsics model: {self.model!r} is not one of {', '.join(MODELS)}")
        try:
            coeffs = tuple(float(c) for c in self.coeffs)
        except (TypeError, ValueError):
            raise IntrinsicsError(f"intrinsics coeffs: {self.coeffs!r} are not numbers") from None
        if len(coeffs) != 5 or not all(math.isfinite(c) for c in coeffs):
            raise IntrinsicsError(f"intrinsics coeffs: need 5 finite values, got {coeffs!r}")
        object.__setattr__(self, "coeffs", coeffs)

    @property
    def pinhole(self) -> tuple[float, float, float, float]:
        """(fx, fy, cx, cy) [px]: PointCloud.intrinsics (the distortion is dropped there)."""
        return self.fx, self.fy, self.ppx, self.ppy


def _undistort(x0: np.ndarray, y0: np.ndarray, model: str, coeffs) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalised coordinates of the distorted (x0, y0); shapes as x0."""
    if model == "none" or not any(coeffs):
        return x0, y0  # every model reduces to the pinhole with zero coefficients
    k1, k2, p1, p2, k3 = coeffs
    x, y = x0, y0
    for _ in range(UNDISTORT_STEPS):
        r2 = x * x + y * y
        radial = 1.0 + ((k3 * r2 + k2) * r2 + k1) * r2
        # librealsense's inverse model evaluates the tangential term at the radially distorted x
        xt, yt = (x * radial, y * radial) if model == "inverse_brown_conrady" else (x, y)
        x = (x0 - (2 * p1 * xt * yt + p2 * (r2 + 2 * xt * xt))) / radial
        y = (y0 - (2 * p2 * xt * yt + p1 * (r2 + 2 * yt * yt))) / radial
    return x, y


def deproject_pixels(u: np.ndarray, v: np.ndarray, depth_m: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """Points in {C} [m] of pixels (u, v) [px] at depth_m [m] along the axis, like
    rs2_deproject_pixel_to_point for each. shapes=(N,) -> (N, 3)."""
    if intr.model not in DEPROJECTABLE:
        raise IntrinsicsError(f"intrinsics model: cannot deproject {intr.model!r} (only {', '.join(DEPROJECTABLE)})")
    u, v, z = (np.asarray(a, float) for a in (u, v, depth_m))
    x, y = _undistort((u - intr.ppx) / intr.fx, (v - intr.ppy) / intr.fy, intr.model, intr.coeffs)
    return np.column_stack([x * z, y * z, z])


def deproject(depth_m: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """Points in {C} [m] of every pixel with a finite depth > 0, row by row (the order of
    drivers/sim/camera.py's unproject). depth_m shape=(H, W) [m] -> camera_p shape=(N, 3)."""
    depth_m = np.asarray(depth_m, float)
    if depth_m.shape != (intr.height, intr.width):
        raise IntrinsicsError(f"intrinsics width/height: {intr.width}x{intr.height} "
                              f"do not fit a depth image of shape {depth_m.shape}")
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(depth_m) & (depth_m > 0)
    v, u = np.nonzero(ok)  # row-major, as boolean indexing
    return deproject_pixels(u, v, depth_m[ok], intr)


def depth_to_metres(raw: np.ndarray, depth_scale: float) -> np.ndarray:
    """z16 depth units -> depth [m] along the axis; 0 (RealSense's "no data") -> NaN.
    raw shape=(H, W) uint16, depth_scale [m/unit] -> shape=(H, W) float."""
    raw = np.asarray(raw)
    out = raw.astype(float) * float(depth_scale)
    out[raw == 0] = np.nan
    return out


def metres_to_depth(depth_m: np.ndarray, depth_scale: float) -> np.ndarray:
    """depth [m] -> z16 units, rounded; NaN, <= 0 or beyond the 16-bit range -> 0 ("no data"),
    as the camera reports them. shape=(H, W) -> shape=(H, W) uint16."""
    with np.errstate(invalid="ignore", over="ignore"):
        units = np.rint(np.asarray(depth_m, float) / float(depth_scale))
        ok = np.isfinite(units) & (units >= 1) & (units <= 65535)
    return np.where(ok, units, 0).astype(np.uint16)


def to_base(camera_p: np.ndarray, base_T_camera: np.ndarray) -> np.ndarray:
    """Points in {C} -> {B}. camera_p shape=(N, 3) [m], base_T_camera shape=(4, 4) -> (N, 3)."""
    T = np.asarray(base_T_camera, float)
    return np.asarray(camera_p, float).reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
