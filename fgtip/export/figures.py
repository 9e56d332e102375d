"""Pictures of an export: the asset in pybullet (its own TinyRenderer, no display needed) and the
replayed moment-tilt curves beside the recorded ones; PNG through matplotlib."""
from __future__ import annotations

import math

import numpy as np

COLOURS = {"recorded": "#444444", "pybullet": "#1f77b4", "mujoco": "#d62728"}


def render_pybullet(urdf: str, path: str, tilts_deg=(0.0,), e_near: float = 0.0, size=(640, 480)) -> None:
    """The asset standing on a table in pybullet, and tipped about its near edge by each of
    tilts_deg (one copy each, side by side along y), rendered to path."""
    import matplotlib.pyplot as plt
    import pybullet as pb
    from scipy.spatial.transform import Rotation
    cid = pb.connect(pb.DIRECT)
    kw = {"physicsClientId": cid}
    try:
        table = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[0.6, 0.6, 0.001], rgbaColor=[0.82, 0.8, 0.76, 1], **kw)
        plane = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, **kw), table, **kw)
        ys = (np.arange(len(tilts_deg)) - (len(tilts_deg) - 1) / 2) * 0.16
        top = 0.0
        for y, t in zip(ys, tilts_deg):
            R = Rotation.from_euler("y", math.radians(t))
            p = np.array([e_near, y, 0.0]) - R.apply([e_near, 0.0, 0.0])  # about the near edge
            b = pb.loadURDF(urdf, basePosition=p.tolist(), baseOrientation=R.as_quat().tolist(), **kw)
            top = max(top, pb.getAABB(b, **kw)[1][2])
        w, h = size
        view = pb.computeViewMatrix(cameraEyePosition=[0.55, -0.75, 0.45 + 0.5 * top], cameraTargetPosition=[0, 0, 0.45 * top],
                                    cameraUpVector=[0, 0, 1], **kw)
        proj = pb.computeProjectionMatrixFOV(fov=40, aspect=w / h, nearVal=0.05, farVal=5, **kw)
        img = pb.getCameraImage(w, h, view, proj, renderer=pb.ER_TINY_RENDERER, lightDirection=[0.4, -0.6, 1], shadow=1, **kw)[2]
        del plane
    finally:
        pb.disconnect(cid)
    plt.imsave(path, np.reshape(np.asarray(img, np.uint8), (h, w, 4))[:, :, :3])


def replay_figure(rows: dict, path: str, summary: dict) -> None:
    """Per trial, the recorded moment against tilt (points) and each simulator's replay (its median
    per tilt bin, a line each, so that one does not hide the other)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fgtip.export.replay import TILT_BIN_DEG
    n = len(rows)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), squeeze=False)
    for ax, (idx, r) in zip(axes[0], sorted(rows.items())):
        rec = r["recorded"]
        keep = np.linspace(0, len(rec.theta) - 1, min(len(rec.theta), 1500)).astype(int)
        ax.scatter(np.degrees(rec.theta[keep]), rec.tau[keep], color=COLOURS["recorded"], s=2, alpha=0.35, label="recorded")
        edges = np.radians(np.arange(0.0, math.degrees(rec.theta.max()) + TILT_BIN_DEG, TILT_BIN_DEG))
        mid = np.degrees(0.5 * (edges[1:] + edges[:-1]))
        for k, dash in (("pybullet", "-"), ("mujoco", "--")):
            if k in r:
                ax.plot(mid, r[k].binned(edges), dash, color=COLOURS[k], lw=1.6, label=f"{k} replay")
        s = summary[idx]
        ax.set_title(f"trial {idx:02d} ({r['edge']}): theta* " + ", ".join(f"{k} {v:.2f}" for k, v in s["theta_star_deg"].items())
                     + " deg", fontsize=8)
        ax.set_xlabel("tilt [deg]")
        ax.set_ylabel("moment about the pivot [N m]")
        ax.legend(fontsize=7, markerscale=4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
