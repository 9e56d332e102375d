"""Put the pose stream on the F/T time base (they may run at different rates)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.trial.records import FtStream, PoseStream


@dataclass(frozen=True)
class Synced:
    t: np.ndarray  # shape=(N,) [s]
    wrench: np.ndarray  # shape=(N, 6) in {S}
    base_t_tip: np.ndarray  # shape=(N, 3)
    base_q_tip: np.ndarray  # shape=(N, 4)
    state: np.ndarray  # shape=(N,) int, zero-order hold


def sync(ft: FtStream, pose: PoseStream) -> Synced:
    """F/T samples inside the pose stream's time span, with the pose linearly interpolated
    (quaternions normalised-linear, fine for the small steps of a 250-500 Hz stream) and the state
    held from the last pose row."""
    inside = (ft.t >= pose.t[0]) & (ft.t <= pose.t[-1])
    t = ft.t[inside]
    pos = np.column_stack([np.interp(t, pose.t, pose.base_t_tip[:, j]) for j in range(3)])
    q = pose.base_q_tip.copy()
    flip = np.r_[False, (q[1:] * q[:-1]).sum(axis=1) < 0]  # keep consecutive quaternions in one hemisphere
    q[np.cumsum(flip) % 2 == 1] *= -1
    qi = np.column_stack([np.interp(t, pose.t, q[:, j]) for j in range(4)])
    qi /= np.linalg.norm(qi, axis=1, keepdims=True)
    k = np.clip(np.searchsorted(pose.t, t, side="right") - 1, 0, len(pose.t) - 1)
    return Synced(t=t, wrench=ft.wrench[inside], base_t_tip=pos, base_q_tip=qi, state=pose.state[k])
