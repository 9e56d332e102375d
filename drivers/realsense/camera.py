"""A RealSense depth camera as a DepthCamera: frame -> metres -> deproject -> {B}."""
from __future__ import annotations

from typing import Protocol

import numpy as np

from core.interfaces import DepthCamera, PointCloud, region_window
from drivers.errors import DriverError
from drivers.realsense.deproject import deproject, depth_to_metres, to_base
from drivers.realsense.frames import DepthFrame


class FrameSource(Protocol):
    """RealSenseSource, TcpFrameSource, or anything else that delivers DepthFrames."""

    def frame(self) -> DepthFrame: ...

    def close(self) -> None: ...


class RealSenseCamera(DepthCamera):
    def __init__(self, source: FrameSource, base_T_camera: np.ndarray, serial: str):
        """base_T_camera shape=(4, 4): the depth image's optical frame {C} (x right, y down, z
        along the axis; for depth aligned to colour, the colour camera's) in {B}, from the
        cell's hand-eye calibration."""
        T = np.array(base_T_camera, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise DriverError(f"camera {serial}: base_T_camera must be a finite 4x4 matrix, got shape {T.shape}")
        self.source, self.base_T_camera, self.serial = source, T, serial

    def capture(self, region_B: np.ndarray | None = None) -> PointCloud:
        """The newest frame's valid depth as points in {B}, with the fields the sim camera
        fills. intrinsics is the pinhole part (fx, fy, ppx, ppy): for a distorted stream it
        only approximates where a point falls, which is enough for border tests."""
        f = self.source.frame()
        if f.serial != self.serial:
            raise DriverError(f"camera {self.serial}: source delivered camera {f.serial}'s frame")
        depth = depth_to_metres(f.depth, f.depth_scale)
        if region_B is not None:  # only the region's window is deprojected
            size = (f.intrinsics.width, f.intrinsics.height)
            window = region_window(self.base_T_camera, f.intrinsics.pinhole, size, region_B) or (0, 0, 0, 0)
            u0, v0, u1, v1 = window
            inside = np.full(depth.shape, np.nan)
            inside[v0:v1, u0:u1] = depth[v0:v1, u0:u1]
            depth = inside
        camera_p = deproject(depth, f.intrinsics)
        return PointCloud(t=float(f.t), points=to_base(camera_p, self.base_T_camera),
                          base_T_camera=self.base_T_camera.copy(), serial=self.serial,
                          intrinsics=f.intrinsics.pinhole, image_size=(f.intrinsics.width, f.intrinsics.height))

    def close(self) -> None:
        self.source.close()
