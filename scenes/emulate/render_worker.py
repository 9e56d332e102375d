"""The emulated cameras' renders in a process of their own: pybullet's renderer holds the GIL for
0.1-0.6 s a frame, which in the cell's process would silence EGM for longer than the driver's
timeout - a real camera never stalls a real controller. The worker keeps a copy of the scene and
renders it at the snapshot (object pose, joint angles) the cell sends with each request."""
from __future__ import annotations

import multiprocessing as mp
import threading

import numpy as np
import pybullet as pb


def _serve(conn, obj: str, pose, seed: int, noise: bool) -> None:
    from drivers.sim.world import SimWorld
    from scenes.cameras import cell_cameras
    from scenes.cell import place
    from scenes.objects import load_spec
    w = SimWorld()
    placed = place(w, load_spec(obj), *pose)
    cams = {c.serial: c for c in cell_cameras(w, seed=seed, noise=noise)}
    conn.send("ready")
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            break
        if msg is None:
            break
        serial, t, obj_pos, obj_quat, joints = msg
        pb.resetBasePositionAndOrientation(placed.body, obj_pos, obj_quat, physicsClientId=w.client)
        for i, q in enumerate(joints):
            pb.resetJointState(w.robot, i, q, physicsClientId=w.client)
        w.time = t
        f = cams[serial].render()
        conn.send((f.t, f.depth.astype(np.float32)))
    w.close()


class RenderWorker:
    def __init__(self, obj: str, pose, seed: int, noise: bool):
        ctx = mp.get_context("spawn")  # no fork of a process with a pybullet client
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, obj, tuple(pose), seed, noise), daemon=True)
        self._proc.start()
        if not self._conn.poll(60) or self._conn.recv() != "ready":
            self._proc.kill()
            self._proc.join(timeout=5)
            raise RuntimeError("the render worker did not start")
        self._lock = threading.Lock()  # one request at a time on the pipe

    def render(self, serial: str, snapshot) -> tuple[float, np.ndarray]:
        with self._lock:
            self._conn.send((serial, *snapshot))
            return self._conn.recv()

    def close(self) -> None:
        try:
            self._conn.send(None)
        except OSError:
            pass
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.kill()
