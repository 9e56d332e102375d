"""The wrist F/T sensor of the sim cell at 500 Hz: the load the tool carries, with the noise,
drift, quantisation and saturation of a Net F/T (parameters: core.noise.NoiseModel)."""
from __future__ import annotations

import collections

import numpy as np

from core.interfaces import ForceTorqueSensor, SensorHealth, WrenchBatch
from core.noise import NoiseModel
from drivers.sim.world import SimWorld


class SimForceTorque(ForceTorqueSensor):
    def __init__(self, world: SimWorld, noise: NoiseModel = NoiseModel(), seed: int = 0, rate_hz: float = 500.0):
        self.world, self.noise, self.rate_hz = world, noise, rate_hz
        self.rng = np.random.default_rng(seed)
        self._rate = np.r_[self.rng.normal(0, noise.drift_force_sd, 3), self.rng.normal(0, noise.drift_torque_sd, 3)]
        self._sd = np.r_[[noise.force_sd] * 3, [noise.torque_sd] * 3]
        self._res = np.r_[[noise.force_resolution] * 3, [noise.torque_resolution] * 3]
        self._quantised = self._res > 0
        self._res_or_1 = np.where(self._quantised, self._res, 1.0)
        self._lim = np.r_[noise.force_range, noise.torque_range]
        self._bias = np.zeros(6)
        self._buf_t: list[float] = []
        self._buf_w: list[np.ndarray] = []
        self._recent: collections.deque = collections.deque(maxlen=16)  # newest (t, wrench) for latest()
        self._white = np.zeros((0, 6))  # white noise drawn in blocks: one rng call a sample is slow
        self._running = False
        self._saturated = 0
        world.every(rate_hz, self._sample)

    def _raw(self) -> np.ndarray:
        """What the gauges see: the load the environment and gravity apply to the tool
        (SimWorld.tool_load), plus drift and white noise; quantised and clipped like the DAQ output."""
        if not len(self._white):
            self._white = self.rng.normal(size=(500, 6)) * self._sd
        w = self.world.tool_load() + self._rate * self.world.time + self._white[0]
        self._white = self._white[1:]
        w = np.where(self._quantised, np.round(w / self._res_or_1) * self._res_or_1, w)
        if np.any(np.abs(w) >= self._lim):
            self._saturated += 1
        return np.clip(w, -self._lim, self._lim)

    def raw(self) -> np.ndarray:
        """One sample as the gauges read it, before any tare (the emulated Net F/T's source).
        shape=(6,) [N, N m] in {S}."""
        return self._raw()

    def _sample(self, world: SimWorld) -> None:
        if self._running:
            w = self._raw() - self._bias
            self._buf_t.append(world.time)
            self._buf_w.append(w)
            self._recent.append((world.time, w))

    def start(self) -> None:
        self._running = True

    def stop(self) -> None:
        self._running = False

    def read(self) -> WrenchBatch:
        t, w = np.array(self._buf_t), np.array(self._buf_w).reshape(-1, 6)
        self._buf_t, self._buf_w = [], []
        return WrenchBatch(t=t, wrench=w)

    def latest(self, n: int = 1) -> WrenchBatch:
        r = list(self._recent)[-n:]
        return WrenchBatch(t=np.array([x[0] for x in r]), wrench=np.array([x[1] for x in r]).reshape(-1, 6))

    def tare(self, duration_s: float = 0.2) -> np.ndarray:
        was = self._running
        self.start()
        self.read()
        self.world.step(int(round(duration_s / self.world.settings.timestep_s)))
        batch = self.read()
        self._bias = self._bias + batch.wrench.mean(axis=0)
        self._recent.clear()
        if not was:
            self.stop()
        return self._bias.copy()

    def health(self) -> SensorHealth:
        return SensorHealth(ok=self._saturated == 0, rate_hz=self.rate_hz, dropped=0, saturated=self._saturated)
