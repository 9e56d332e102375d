"""The model's residuals as pure numpy functions of the variables, each with its Jacobian.

Shared by the GTSAM factors, the scipy point-fit baseline and the Cramer-Rao bound, so the three
see exactly the same model. Residuals are in physical units ([N m], [m], [N]); the factors divide
by sigma.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.models.moment import gravity_moment
from core.models.tilt import plane_angle


@dataclass(frozen=True)
class TipBlock:
    """Lifted press-and-pull samples of one trial, constant with respect to the variables.
    Positions are (x_O, z_O) relative to the *vision* pivot; the graph's offset delta moves it."""

    tau_y: np.ndarray  # shape=(n,) applied moment about the vision pivot's y_O [N m]
    force_xz: np.ndarray  # shape=(n, 2) applied force on the object, x_O and z_O [N]
    tip_q: np.ndarray  # shape=(n, 2) fingertip centre [m]
    tip_q_rest: np.ndarray  # shape=(2,) fingertip centre at rest (hold phase) [m]
    sensor_q: np.ndarray  # shape=(n, 2) sensor origin, lever of a force bias [m]
    dt_tare: np.ndarray  # shape=(n,) time since the tare [s]
    sign: np.ndarray  # shape=(n,) +1 pull, -1 return: sign of the hysteresis torque
    far_edge: bool
    gravity: float

    def __len__(self) -> int:
        return len(self.tau_y)

    def take(self, idx) -> TipBlock:
        return TipBlock(self.tau_y[idx], self.force_xz[idx], self.tip_q[idx], self.tip_q_rest,
                        self.sensor_q[idx], self.dt_tare[idx], self.sign[idx], self.far_edge,
                        self.gravity)


def _dpsi_ddelta(u: np.ndarray) -> np.ndarray:
    """d plane_angle(q - delta) / d delta for u = q - delta. shape=(..., 2)."""
    r2 = (u * u).sum(axis=-1, keepdims=True)
    return np.concatenate([-u[..., 1:2], u[..., 0:1]], axis=-1) / r2


def tilt(block: TipBlock, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tilt theta [rad] about the true pivot (vision pivot + delta) and d theta / d delta (n, 2)."""
    u = block.tip_q - delta
    u0 = block.tip_q_rest - delta
    theta = plane_angle(u) - plane_angle(u0)
    return theta, _dpsi_ddelta(u) - _dpsi_ddelta(u0)


def tip_torque(block: TipBlock, m: float, x_c: float, z_c: float, width: float, b: float,
               delta: np.ndarray, drift: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Moment balance residual [N m] per sample: measured applied moment about the true pivot,
    bias-corrected, minus m g (x_arm cos theta - z_c sin theta) + sign * b.

    x_arm = x_c (near edge) or width - x_c (far edge). delta: shape=(2,) pivot offset [m].
    The sensor bias seen in {O} is offset + drift * dt: offset shape=(3,) (f_x [N], f_z [N],
    tau_y [N m]) at the tare, drift shape=(3,) its rate [N/s, N/s, N m/s].
    Returns (r (n,), Jacobians by variable name, each (n, dim))."""
    g = block.gravity
    theta, dtheta = tilt(block, delta)
    c, s = np.cos(theta), np.sin(theta)
    x_arm = width - x_c if block.far_edge else x_c
    model = gravity_moment(theta, m, x_arm, z_c, g)
    fx, fz = block.force_xz[:, 0], block.force_xz[:, 1]
    px, pz = block.sensor_q[:, 0], block.sensor_q[:, 1]
    dt = block.dt_tare
    bias = offset + drift * dt[:, None]  # shape=(n, 3)
    measured = (block.tau_y - delta[1] * fx + delta[0] * fz
                + bias[:, 2] + pz * bias[:, 0] - px * bias[:, 1])
    r = measured - model - block.sign * b
    dmodel_dtheta = -m * g * (x_arm * s + z_c * c)
    J = {
        "m": (-g * (x_arm * c - z_c * s))[:, None],
        "x_c": ((m * g * c) if block.far_edge else (-m * g * c))[:, None],
        "z_c": (m * g * s)[:, None],
        "width": ((-m * g * c) if block.far_edge else np.zeros_like(c))[:, None],
        "b": (-block.sign.astype(float))[:, None],
        "delta": np.column_stack([fz, -fx]) - dmodel_dtheta[:, None] * dtheta,
        "drift": np.column_stack([pz * dt, -px * dt, dt]),
        "offset": np.column_stack([pz, -px, np.ones_like(px)]),
    }
    return r, J


def arc(points: np.ndarray, delta: np.ndarray, radius: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Fingertip on a circle about the true pivot: |q - delta| - R [m]. points: shape=(n, 2)."""
    u = points - delta
    d = np.linalg.norm(u, axis=1)
    return d - radius, {"delta": -u / d[:, None], "radius": -np.ones((len(d), 1))}


def slip(f_t: float, f_down: float, gravity: float, mu_t: float, m: float) -> tuple[np.ndarray, dict]:
    """Mode 1 at slip onset: mu_t (m g + f_down) - f_t [N]."""
    r = np.array([mu_t * (m * gravity + f_down) - f_t])
    return r, {"mu_t": np.array([[m * gravity + f_down]]), "m": np.array([[mu_t * gravity]])}


def drift_window(dt_tare: float, mean_reading: np.ndarray, drift: np.ndarray,
                 offset: np.ndarray) -> tuple[np.ndarray, dict]:
    """Out-of-contact window: its mean reading (f_x, f_z, tau_y in {O}) is the bias,
    offset + rate * dt."""
    return offset + drift * dt_tare - mean_reading, {"drift": dt_tare * np.eye(3), "offset": np.eye(3)}


def amplitudes(phi: np.ndarray, m: float, x_c: float, z_c: float, width: float, far_edge: bool,
               gravity: float) -> tuple[np.ndarray, dict]:
    """A trial's (or pooled trials') observed amplitudes phi = (A, B) = (m g x_arm, m g z_c)
    [N m] against the object's: g (m x_arm, m z_c) - phi, x_arm = x_c or width - x_c."""
    g = gravity
    x_arm = width - x_c if far_edge else x_c
    r = np.array([g * m * x_arm - phi[0], g * m * z_c - phi[1]])
    J = {"m": np.array([[g * x_arm], [g * z_c]]),
         "x_c": np.array([[-g * m if far_edge else g * m], [0.0]]),
         "z_c": np.array([[0.0], [g * m]]),
         "width": np.array([[g * m if far_edge else 0.0], [0.0]])}
    return r, J
