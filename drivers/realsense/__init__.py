"""Intel RealSense D435 depth cameras (docs/design.md, "Hardware protocols"): a frame source per
serial (pyrealsense2 on hardware, or the emulator's cameras over TCP), librealsense's
deprojection in numpy, and a DepthCamera that turns each frame into a PointCloud in {B}.

    source = RealSenseSource("123456789012")          # or TcpFrameSource("127.0.0.1", port, serial)
    camera = RealSenseCamera(source, base_T_camera, "123456789012")
    cloud = camera.capture()

pyrealsense2 is imported only when a RealSenseSource is opened."""
from drivers.realsense.camera import RealSenseCamera
from drivers.realsense.deproject import Intrinsics, IntrinsicsError, deproject, depth_to_metres, metres_to_depth, to_base
from drivers.realsense.frames import DepthFrame, FrameError, RealSenseSource, TcpFrameSource, decode_frame, encode_frame

__all__ = ["RealSenseCamera", "Intrinsics", "IntrinsicsError", "deproject", "depth_to_metres",
           "metres_to_depth", "to_base", "DepthFrame", "FrameError", "RealSenseSource",
           "TcpFrameSource", "decode_frame", "encode_frame"]
