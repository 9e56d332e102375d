"""The wrist F/T sensor of the sim cell at 500 Hz: the load the tool carries, with the noise,
drift, quantisation and saturation of a Net F/T (parameters: core.noise.NoiseModel)."""
from __future__ import annotations

import numpy as np

from core.interfaces import ForceTorqueSensor, SensorHealth, WrenchBatch
from core.noise import NoiseModel
from drivers.sim.world import SimWorld


class SimForceTorque(ForceTorqueSensor):
    """The physics is sampled at the sensor's rate (SimWorld.tool_load after the step that ends
    each period); drift, noise, quantisation, saturation and the tare are applied to the pending
    samples as a block when a reading is asked for (read, latest, health, tare): per sample the
    same numbers, in the same order of noise draws, at a fraction of the per-sample cost."""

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
        self._pending_t: list[float] = []  # sampled physics, not yet through the sensor model
        self._pending_load: list[np.ndarray] = []
        self._buf_t: list[np.ndarray] = []  # processed blocks since the last read()
        self._buf_w: list[np.ndarray] = []
        self._recent_t = np.zeros(0)  # the newest processed samples, for latest()
        self._recent_w = np.zeros((0, 6))
        self._white = np.zeros((0, 6))  # white noise drawn in blocks of 500 rows, used in order
        self._running = False
        self._saturated = 0
        world.every(rate_hz, self._sample)

    _RECENT = 16  # samples latest() can return

    def _noise_rows(self, n: int) -> np.ndarray:
        """The next n rows of white noise (blocks drawn as they run out, as one sample at a time would)."""
        rows = []
        while n > 0:
            if not len(self._white):
                self._white = self.rng.normal(size=(500, 6)) * self._sd
            k = min(n, len(self._white))
            rows.append(self._white[:k])
            self._white, n = self._white[k:], n - k
        return rows[0] if len(rows) == 1 else np.concatenate(rows)

    def _model(self, load: np.ndarray, t: np.ndarray) -> np.ndarray:
        """What the gauges report for the tool loads shape=(n, 6) at sim times t: plus drift and
        white noise; quantised and clipped like the DAQ output."""
        w = load + self._rate * t[:, None] + self._noise_rows(len(t))
        w = np.where(self._quantised, np.round(w / self._res_or_1) * self._res_or_1, w)
        self._saturated += int(np.count_nonzero(np.any(np.abs(w) >= self._lim, axis=1)))
        return np.clip(w, -self._lim, self._lim)

    def _flush(self) -> None:
        if not self._pending_t:
            return
        n = min(len(self._pending_t), len(self._pending_load))  # an interrupt may land between the appends
        t = np.array(self._pending_t[:n])
        w = self._model(np.array(self._pending_load[:n]), t) - self._bias
        self._pending_t, self._pending_load = [], []
        self._buf_t.append(t)
        self._buf_w.append(w)
        self._recent_t = np.concatenate([self._recent_t, t])[-self._RECENT:]
        self._recent_w = np.concatenate([self._recent_w, w])[-self._RECENT:]

    def raw(self) -> np.ndarray:
        """One sample as the gauges read it now, before any tare (the emulated Net F/T's source).
        shape=(6,) [N, N m] in {S}."""
        self._flush()
        return self._model(self.world.tool_load()[None], np.array([self.world.time]))[0]

    def _sample(self, world: SimWorld) -> None:
        if self._running:
            self._pending_t.append(world.time)
            self._pending_load.append(world.tool_load())

    def start(self) -> None:
        self._running = True

    def stop(self) -> None:
        self._running = False

    def read(self) -> WrenchBatch:
        self._flush()
        if not self._buf_t:
            return WrenchBatch(t=np.zeros(0), wrench=np.zeros((0, 6)))
        t, w = np.concatenate(self._buf_t), np.concatenate(self._buf_w)
        self._buf_t, self._buf_w = [], []
        return WrenchBatch(t=t, wrench=w)

    def latest(self, n: int = 1) -> WrenchBatch:
        self._flush()
        k = min(max(int(n), 0), len(self._recent_t))
        return WrenchBatch(t=self._recent_t[len(self._recent_t) - k:], wrench=self._recent_w[len(self._recent_w) - k:])

    def tare(self, duration_s: float = 0.2) -> np.ndarray:
        was = self._running
        self.start()
        self.read()
        self.world.step(int(round(duration_s / self.world.settings.timestep_s)))
        batch = self.read()
        self._bias = self._bias + batch.wrench.mean(axis=0)
        self._recent_t, self._recent_w = np.zeros(0), np.zeros((0, 6))
        if not was:
            self.stop()
        return self._bias.copy()

    def health(self) -> SensorHealth:
        self._flush()
        return SensorHealth(ok=self._saturated == 0, rate_hz=self.rate_hz, dropped=0, saturated=self._saturated)
