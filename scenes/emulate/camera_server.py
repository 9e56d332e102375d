"""One emulated D435 on TCP: each request renders the sim camera and answers with its depth as
a RealSense would deliver it (z16 units, 0 = no data), in drivers/realsense/frames.py's wire
format, so that drivers.realsense.TcpFrameSource + RealSenseCamera run against the sim cell.

    server = CameraServer(sim_camera, lock)             # lock: the one the physics loop holds
    camera = RealSenseCamera(TcpFrameSource("127.0.0.1", server.port, sim_camera.serial),
                             sim_camera.base_T_camera, sim_camera.serial)
"""
from __future__ import annotations

import math
import socket
import threading

from drivers.errors import DriverError
from drivers.realsense.deproject import Intrinsics, metres_to_depth
from drivers.realsense.frames import REQUEST, DepthFrame, encode_frame
from drivers.sim.camera import SimDepthCamera

REQUEST_REST_TIMEOUT_S = 5.0  # once a request has begun, the rest must follow within this


class CameraServer:
    def __init__(self, camera: SimDepthCamera, lock: threading.Lock, host: str = "127.0.0.1", port: int = 0,
                 depth_scale: float = 1e-4):
        """Serve camera on host:port (0: any free port, see .port) from a daemon thread, one more
        per connection. depth_scale [m/unit]: 1e-4 covers 6.5 m, beyond the sim's 3 m far plane.
        Renders happen under lock: pybullet is not thread-safe."""
        if not (math.isfinite(depth_scale) and depth_scale > 0):
            raise DriverError(f"camera server {camera.serial}: depth_scale {depth_scale} must be finite and > 0")
        self.camera, self.lock, self.depth_scale = camera, lock, float(depth_scale)
        m = camera.model
        fx, fy, cx, cy = camera.intrinsics
        self.intrinsics = Intrinsics(m.width, m.height, fx, fy, cx, cy, "none")
        self.served = 0  # frames sent
        self.last_error = ""  # why the last connection ended abnormally, for diagnosis
        self._listener = socket.create_server((host, port))
        self._listener.settimeout(0.2)  # the accept loop wakes up to notice close()
        self.host, self.port = self._listener.getsockname()[:2]
        self._closed = threading.Event()
        self._conns: set[socket.socket] = set()
        self._conns_lock = threading.Lock()
        self._thread = threading.Thread(target=self._accept_loop, name=f"camera-server-{camera.serial}", daemon=True)
        self._thread.start()

    def frame(self) -> DepthFrame:
        """Render now and quantise the depth as the camera reports it."""
        with self.lock:
            f = self.camera.render()
        return DepthFrame(f.t, metres_to_depth(f.depth, self.depth_scale), self.depth_scale, self.intrinsics,
                          self.camera.serial)

    def _accept_loop(self) -> None:
        while not self._closed.is_set():
            try:
                conn, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                break  # listener closed
            with self._conns_lock:
                if self._closed.is_set():
                    conn.close()
                    break
                self._conns.add(conn)
            threading.Thread(target=self._serve, args=(conn,), daemon=True,
                             name=f"camera-conn-{self.camera.serial}").start()

    def _read_request(self, conn: socket.socket) -> bytes:
        """The next request's bytes, or b"" when the client closed."""
        conn.settimeout(None)  # clients may idle for minutes between captures
        first = conn.recv(len(REQUEST))
        if not first:
            return b""
        buf = first
        conn.settimeout(REQUEST_REST_TIMEOUT_S)
        while len(buf) < len(REQUEST):
            chunk = conn.recv(len(REQUEST) - len(buf))
            if not chunk:
                return b""
            buf += chunk
        return buf

    def _serve(self, conn: socket.socket) -> None:
        """Answer requests until the client closes or sends anything but REQUEST; a failure
        ends this connection only."""
        try:
            while not self._closed.is_set():
                if self._read_request(conn) != REQUEST:
                    return
                conn.sendall(encode_frame(self.frame()))
                self.served += 1
        except Exception as e:  # noqa: BLE001 - a bad client or a failed render must not stop the server
            self.last_error = f"{type(e).__name__}: {e}"
        finally:
            with self._conns_lock:
                self._conns.discard(conn)
            conn.close()

    def close(self) -> None:
        self._closed.set()
        self._listener.close()
        with self._conns_lock:
            conns, self._conns = list(self._conns), set()
        for conn in conns:
            try:
                conn.shutdown(socket.SHUT_RDWR)  # wakes the thread blocked in recv
            except OSError:
                pass
            conn.close()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> CameraServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
