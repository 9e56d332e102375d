"""Depth frames and their sources: a RealSense D435 through pyrealsense2, or the emulator's
cameras over TCP (scenes/emulate/camera_server.py).

Wire format (TCP, one request -> one frame, any number of requests per connection):

    request   4 bytes  b"FGRQ"
    response  header, 135 bytes big-endian (struct HEADER ">4sHHHB32sdddddd5dI"):
                magic       4s   b"FGDF"
                version     u16  1
                width       u16  [px], 1..4096
                height      u16  [px], 1..4096
                model       u8   index into MODELS (0 "none", 1 "modified_brown_conrady",
                                 2 "inverse_brown_conrady", 3 "ftheta", 4 "brown_conrady",
                                 5 "kannala_brandt4": librealsense's rs2_distortion order)
                serial      32s  ASCII, NUL-padded
                t           f64  [s] capture time (the emulator: its world clock)
                depth_scale f64  [m/unit], > 0
                fx, fy      f64  [px], > 0
                ppx, ppy    f64  [px]
                coeffs      5 x f64 (k1, k2, p1, p2, k3)
                payload     u32  payload length [bytes] = 2 width height
              payload: width x height big-endian u16 depth units, row by row; 0 = no data.

Every float is finite. A server closes the connection on a request that is not b"FGRQ"."""
from __future__ import annotations

import math
import socket
import struct
import time
from dataclasses import dataclass

import numpy as np

from drivers.errors import DriverError, SensorTimeoutError
from drivers.realsense.deproject import MODELS, Intrinsics, IntrinsicsError

REQUEST = b"FGRQ"
MAGIC = b"FGDF"
VERSION = 1
HEADER = struct.Struct(">4sHHHB32sdddddd5dI")
MAX_SIDE = 4096  # px: larger than any RealSense stream, small enough that a payload fits memory
SERIAL_BYTES = 32


class FrameError(DriverError):
    """A depth frame that is malformed (bad magic, sizes, non-finite values...)."""


@dataclass(frozen=True)
class DepthFrame:
    """One depth image as the camera delivers it: t [s]; depth shape=(H, W) uint16 in units of
    depth_scale [m/unit], 0 = no data; the intrinsics of that image; the camera's serial."""

    t: float
    depth: np.ndarray
    depth_scale: float
    intrinsics: Intrinsics
    serial: str


# ---- wire format (pure) -------------------------------------------------------------------
def encode_frame(frame: DepthFrame) -> bytes:
    """The frame as header + payload (module docstring). FrameError if it cannot be sent."""
    intr, depth = frame.intrinsics, np.asarray(frame.depth)
    if depth.dtype != np.uint16 or depth.shape != (intr.height, intr.width):
        raise FrameError(f"camera {frame.serial}: depth {depth.dtype} {depth.shape} "
                         f"is not uint16 of shape ({intr.height}, {intr.width})")
    if max(intr.width, intr.height) > MAX_SIDE:
        raise FrameError(f"camera {frame.serial}: {intr.width}x{intr.height} exceeds {MAX_SIDE} px")
    try:
        serial = frame.serial.encode("ascii")
    except UnicodeEncodeError:
        raise FrameError(f"camera {frame.serial!r}: serial is not ASCII") from None
    if len(serial) > SERIAL_BYTES or not frame.serial.isprintable():
        raise FrameError(f"camera {frame.serial!r}: serial not printable or longer than {SERIAL_BYTES} bytes")
    values = (frame.t, frame.depth_scale, intr.fx, intr.fy, intr.ppx, intr.ppy, *intr.coeffs)
    if not all(math.isfinite(x) for x in values) or frame.depth_scale <= 0:
        raise FrameError(f"camera {frame.serial}: t or depth_scale not finite / positive")
    header = HEADER.pack(MAGIC, VERSION, intr.width, intr.height, MODELS.index(intr.model), serial,
                         *values, depth.nbytes)
    return header + depth.astype(">u2").tobytes()


def decode_header(buf: bytes) -> tuple:
    """The header's fields (HEADER order), checked; FrameError on anything malformed."""
    if len(buf) < HEADER.size:
        raise FrameError(f"depth frame: {len(buf)} bytes, shorter than the {HEADER.size}-byte header")
    fields = HEADER.unpack_from(buf)
    magic, version, width, height, model, serial_b = fields[:6]
    if magic != MAGIC:
        raise FrameError(f"depth frame: bad magic {magic!r}")
    if version != VERSION:
        raise FrameError(f"depth frame: version {version}, expected {VERSION}")
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise FrameError(f"depth frame: size {width}x{height} outside 1..{MAX_SIDE}")
    if model >= len(MODELS):
        raise FrameError(f"depth frame: unknown distortion model {model}")
    try:
        serial = serial_b.rstrip(b"\0").decode("ascii")
    except UnicodeDecodeError:
        raise FrameError(f"depth frame: serial {serial_b!r} is not ASCII") from None
    if "\0" in serial or not serial.isprintable():
        raise FrameError(f"depth frame: serial {serial_b!r} is not printable")
    t, depth_scale, *_, payload = fields[6:]
    if not all(math.isfinite(x) for x in fields[6:-1]):
        raise FrameError(f"camera {serial}: non-finite t, depth_scale or intrinsics in the header")
    if not depth_scale > 0:
        raise FrameError(f"camera {serial}: depth_scale {depth_scale} is not > 0")
    if payload != 2 * width * height:
        raise FrameError(f"camera {serial}: payload {payload} bytes does not fit {width}x{height} u16")
    return fields


def decode_frame(buf: bytes) -> DepthFrame:
    """The DepthFrame in buf (exactly one header + payload). Raises FrameError, never another
    exception, on malformed input."""
    fields = decode_header(buf)
    _, _, width, height, model, _, t, depth_scale, fx, fy, ppx, ppy, *rest = fields
    coeffs, payload = rest[:5], rest[5]
    serial = fields[5].rstrip(b"\0").decode("ascii")
    if len(buf) != HEADER.size + payload:
        raise FrameError(f"camera {serial}: {len(buf) - HEADER.size} payload bytes, header says {payload}")
    try:
        intr = Intrinsics(width, height, fx, fy, ppx, ppy, MODELS[model], tuple(coeffs))
    except IntrinsicsError as e:
        raise FrameError(f"camera {serial}: {e}") from None
    depth = np.frombuffer(buf, ">u2", count=width * height, offset=HEADER.size).reshape(height, width)
    return DepthFrame(t, depth.astype(np.uint16), depth_scale, intr, serial)


# ---- sources ------------------------------------------------------------------------------
def _recv_exactly(sock: socket.socket, n: int, deadline: float, what: str) -> bytes:
    """n bytes from sock before the monotonic deadline [s]; SensorTimeoutError / DriverError."""
    chunks, got = [], 0
    while got < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(n - got, 1 << 20))
        if not chunk:
            raise ConnectionError(f"closed by the server after {got} of {n} {what} bytes")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


class TcpFrameSource:
    """Frames of one emulated camera from a CameraServer at host:port (the wire format above).
    Each frame() sends a request and waits at most timeout_s [s] for the whole answer."""

    def __init__(self, host: str, port: int, serial: str, timeout_s: float = 5.0):
        self.host, self.port, self.serial, self.timeout_s = host, int(port), serial, float(timeout_s)
        self._sock: socket.socket | None = None

    def _connect(self) -> socket.socket:
        if self._sock is None:
            try:
                self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
            except OSError as e:
                raise DriverError(f"camera {self.serial}: cannot connect to {self.host}:{self.port}: {e}") from None
        return self._sock

    def frame(self) -> DepthFrame:
        sock = self._connect()
        deadline = time.monotonic() + self.timeout_s
        try:
            sock.settimeout(self.timeout_s)
            sock.sendall(REQUEST)
            header = _recv_exactly(sock, HEADER.size, deadline, "header")
            payload = decode_header(header)[-1]  # checked before reading that many bytes
            buf = header + _recv_exactly(sock, payload, deadline, "payload")
        except TimeoutError:
            self.close()  # the stream is out of step now: reconnect on the next request
            raise SensorTimeoutError(f"camera {self.serial}: no frame from {self.host}:{self.port} "
                                     f"within {self.timeout_s} s") from None
        except FrameError:
            self.close()
            raise
        except OSError as e:  # ConnectionError included
            self.close()
            raise DriverError(f"camera {self.serial}: link to {self.host}:{self.port} failed: {e}") from None
        frame = decode_frame(buf)
        if frame.serial != self.serial:
            raise FrameError(f"camera {self.serial}: the server at {self.host}:{self.port} sent camera {frame.serial}'s frame")
        return frame

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def intrinsics_from_rs(intr) -> Intrinsics:
    """Intrinsics from a pyrealsense2.intrinsics (video_stream_profile.get_intrinsics())."""
    return Intrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy, intr.model.name,
                      tuple(intr.coeffs))


class RealSenseSource:
    """A D435 by serial through pyrealsense2: one pipeline, depth z16 and colour at width x
    height [px] and fps, depth aligned to colour (rs.align), so each frame carries the colour
    stream's intrinsics (inverse Brown-Conrady on a D435). t is the frame's timestamp [s] in
    librealsense's global time domain (the host clock). DriverError when no connected device
    has that serial or the pipeline cannot start; SensorTimeoutError when no frame arrives
    within timeout_s [s]."""

    def __init__(self, serial: str, width: int = 848, height: int = 480, fps: int = 30, timeout_s: float = 5.0):
        try:
            import pyrealsense2 as rs
        except ImportError as e:
            raise DriverError(f"camera {serial}: pyrealsense2 is not importable: {e}") from None
        self.serial, self.timeout_s, self._rs = serial, float(timeout_s), rs
        try:
            connected = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
        except RuntimeError as e:
            raise DriverError(f"camera {serial}: cannot list RealSense devices: {e}") from None
        if serial not in connected:
            raise DriverError(f"camera {serial}: no RealSense with that serial is connected "
                              f"(connected: {', '.join(connected) or 'none'})")
        config = rs.config()
        config.enable_device(serial)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        self._pipeline = rs.pipeline()
        try:
            profile = self._pipeline.start(config)
            self.depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        except RuntimeError as e:
            raise DriverError(f"camera {serial}: cannot start depth {width}x{height} z16 + colour at {fps} fps: {e}") from None
        self._align = rs.align(rs.stream.color)
        self._open = True

    def frame(self) -> DepthFrame:
        if not self._open:
            raise DriverError(f"camera {self.serial}: source is closed")
        try:
            ok, frames = self._pipeline.try_wait_for_frames(int(self.timeout_s * 1000))
        except RuntimeError as e:
            raise DriverError(f"camera {self.serial}: {e}") from None
        if not ok:
            raise SensorTimeoutError(f"camera {self.serial}: no frames within {self.timeout_s} s")
        depth = self._align.process(frames).get_depth_frame()
        if not depth:
            raise SensorTimeoutError(f"camera {self.serial}: frame set without depth")
        intr = intrinsics_from_rs(depth.profile.as_video_stream_profile().get_intrinsics())
        raw = np.asanyarray(depth.get_data()).copy()  # the frame's buffer returns to librealsense
        return DepthFrame(depth.get_timestamp() / 1000.0, raw, self.depth_scale, intr, self.serial)

    def close(self) -> None:
        if self._open:
            self._open = False
            self._pipeline.stop()
