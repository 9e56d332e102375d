"""The error sources of a synthetic trial. Defaults follow docs/design.md, "The sim cell" (SI-65-5 Net F/T, IRB120
proprioception, D435 vision pivot)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class NoiseModel:
    force_sd: float = 0.03  # [N] white, per axis
    torque_sd: float = 0.00075  # [N m]
    force_resolution: float = 1 / 80  # [N] quantisation step (SI-65-5)
    torque_resolution: float = 1 / 1333  # [N m]
    force_range: tuple = (65.0, 65.0, 200.0)  # [N] saturation
    torque_range: tuple = (5.0, 5.0, 5.0)  # [N m]
    drift_force_sd: float = 2e-4  # [N/s] SD of the linear bias drift rate, per axis
    drift_torque_sd: float = 1e-5  # [N m/s]
    pose_sd: float = 2e-5  # [m] fingertip position, per axis
    pivot_sd: float = 2e-3  # [m] vision pivot error in the tipping plane
    axis_sd: float = math.radians(0.5)  # [rad] vision pivot axis yaw error
    hysteresis_frac: float = 0.02  # hysteresis torque as a fraction of m g x_c
    outlier_rate: float = 0.0  # fraction of F/T samples replaced by spikes
    outlier_force: float = 2.0  # [N] spike size
    stale_tare_force: float = 0.0  # [N] SD of a constant bias left by an old tare, per axis
    stale_tare_torque: float = 0.0  # [N m]

    @staticmethod
    def off() -> NoiseModel:
        """Exact signals (hysteresis kept: it is physics, not noise)."""
        return NoiseModel(force_sd=0, torque_sd=0, force_resolution=0, torque_resolution=0,
                          drift_force_sd=0, drift_torque_sd=0, pose_sd=0, pivot_sd=1e-4, axis_sd=0)

    def scaled(self, **kw) -> NoiseModel:
        return replace(self, **kw)

    def quantised_force_var(self) -> float:
        return self.force_sd ** 2 + self.force_resolution ** 2 / 12

    def quantised_torque_var(self) -> float:
        return self.torque_sd ** 2 + self.torque_resolution ** 2 / 12


def sensor_reading(w_true: np.ndarray, t: np.ndarray, noise: NoiseModel, rng: np.random.Generator) -> np.ndarray:
    """True wrench in {S} shape=(N, 6) -> what the sensor reports: linear bias drift from the tare
    at t[0], white noise, spikes, quantisation, saturation."""
    rate = np.r_[rng.normal(0, noise.drift_force_sd, 3), rng.normal(0, noise.drift_torque_sd, 3)]
    sd = np.r_[[noise.force_sd] * 3, [noise.torque_sd] * 3]
    w = w_true + (t - t[0])[:, None] * rate + rng.normal(size=w_true.shape) * sd
    if noise.stale_tare_force > 0 or noise.stale_tare_torque > 0:
        w += np.r_[rng.normal(0, noise.stale_tare_force, 3), rng.normal(0, noise.stale_tare_torque, 3)]
    if noise.outlier_rate > 0:
        hit = rng.random(len(t)) < noise.outlier_rate
        w[hit, :3] += rng.choice([-1, 1], size=(hit.sum(), 3)) * noise.outlier_force
    res = np.r_[[noise.force_resolution] * 3, [noise.torque_resolution] * 3]
    q = res > 0
    w[:, q] = np.round(w[:, q] / res[q]) * res[q]
    lim = np.r_[noise.force_range, noise.torque_range]
    return np.clip(w, -lim, lim)
