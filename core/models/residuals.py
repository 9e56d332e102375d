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


ROLL_NEWTON_STEPS = 4  # the tilt's fixed point contracts by rho / R ~ 1e-2 a step; 4 reach 1e-12 rad


def tilt(block: TipBlock, delta: np.ndarray, rho: float = 0.0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Tilt theta [rad] of an object rolling on its edge, and its Jacobians.

    The edge is rounded with radius rho [m] (rho = 0: a sharp pivot). At rest it touches the table
    at vision pivot + delta, so its centre is c0 = delta + (0, rho); tilted by theta the object has
    rolled rho theta along x_O, c = c0 + (rho theta, 0), and the fingertip, rigid with it, keeps its
    angle about c: theta = angle(q - c(theta)) - angle(q_rest - c0), solved by Newton's method.
    Returns (theta (n,), {"delta": (n, 2), "rho": (n, 1)})."""
    c0 = np.asarray(delta, float) + np.array([0.0, rho])
    u0 = block.tip_q_rest - c0
    psi0 = plane_angle(u0)
    theta = plane_angle(block.tip_q - c0) - psi0
    for _ in range(ROLL_NEWTON_STEPS if rho else 0):
        u = block.tip_q - c0 - np.column_stack([rho * theta, np.zeros_like(theta)])
        g = plane_angle(u) - psi0 - theta
        theta = theta + g / (1.0 + rho * u[:, 1] / (u * u).sum(axis=1))
    u = block.tip_q - c0 - np.column_stack([rho * theta, np.zeros_like(theta)])
    D, D0 = _dpsi_ddelta(u), _dpsi_ddelta(u0)  # d angle / d (centre)
    k = 1.0 - rho * D[:, 0]  # 1 + rho d angle(u) / d u_x: the centre moves with theta
    J = {"delta": (D - D0) / k[:, None],
         "rho": ((theta * D[:, 0] + D[:, 1] - D0[1]) / k)[:, None]}
    return theta, J


def tip_torque(block: TipBlock, m: float, x_c: float, z_c: float, width: float, b: float,
               delta: np.ndarray, drift: np.ndarray, offset: np.ndarray, rho: float = 0.0,
               arm_shift: float = 0.0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Moment balance residual [N m] per sample: measured applied moment about the table contact,
    bias-corrected, minus m g (x_arm cos theta - (z_c - rho) sin theta) + sign * b.

    The contact is at vision pivot + delta + (rho theta, 0): on an edge of rounding rho [m] it
    rolls outwards as the object tips (rho = 0: a fixed pivot); the CoM's lever is taken about the
    rounding's centre, which stays above the contact. z_c is the CoM's height above the table.
    x_arm = x_c (near edge) or width - x_c (far edge), plus arm_shift [m]: x_c and the width
    measured from the side faces, the contact at rest is inset under the object (arm_shift < 0).
    The sensor bias seen in {O} is offset + drift * dt: offset shape=(3,) (f_x [N], f_z [N],
    tau_y [N m]) at the tare, drift shape=(3,) its rate [N/s, N/s, N m/s].
    Returns (r (n,), Jacobians by variable name, each (n, dim))."""
    g = block.gravity
    theta, dth = tilt(block, delta, rho)
    c, s = np.cos(theta), np.sin(theta)
    x_arm = (width - x_c if block.far_edge else x_c) + arm_shift
    h = z_c - rho
    model = gravity_moment(theta, m, x_arm, h, g)
    fx, fz = block.force_xz[:, 0], block.force_xz[:, 1]
    px, pz = block.sensor_q[:, 0], block.sensor_q[:, 1]
    dt = block.dt_tare
    bias = offset + drift * dt[:, None]  # shape=(n, 3)
    measured = (block.tau_y - delta[1] * fx + (delta[0] + rho * theta) * fz
                + bias[:, 2] + pz * bias[:, 0] - px * bias[:, 1])
    r = measured - model - block.sign * b
    dr_dtheta = rho * fz + m * g * (x_arm * s + h * c)
    d_delta = np.column_stack([fz, -fx]) + dr_dtheta[:, None] * dth["delta"]
    J = {
        "m": (-g * (x_arm * c - h * s))[:, None],
        "x_c": ((m * g * c) if block.far_edge else (-m * g * c))[:, None],
        "z_c": (m * g * s)[:, None],
        "width": ((-m * g * c) if block.far_edge else np.zeros_like(c))[:, None],
        "b": (-block.sign.astype(float))[:, None],
        "delta": d_delta,
        "drift": np.column_stack([pz * dt, -px * dt, dt]),
        "offset": np.column_stack([pz, -px, np.ones_like(px)]),
        "rho": (theta * fz - m * g * s)[:, None] + dr_dtheta[:, None] * dth["rho"],
    }
    return r, J


def arc(points: np.ndarray, delta: np.ndarray, radius: float, rho: float = 0.0,
        rest: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Fingertip at distance R from the edge's rounding centre: |q - c| - R [m], points shape=(n, 2).
    c = delta + (0, rho) at rest and rolls by rho theta (see tilt; rest: the fingertip at rest,
    needed when rho > 0, and for d / d rho at rho = 0). rho = 0: a circle about the fixed pivot
    delta."""
    if not rho:  # the circle about a fixed pivot: the arc factors' hot path needs no tilt
        u = points - np.asarray(delta, float)
        d = np.linalg.norm(u, axis=1)
        e = u / d[:, None]
        J = {"delta": -e, "radius": -np.ones((len(d), 1))}
        if rest is not None:  # d / d rho at 0 needs the tilt about the pivot
            theta = plane_angle(u) - plane_angle(np.asarray(rest, float) - delta)
            J["rho"] = (-(e[:, 0] * theta + e[:, 1]))[:, None]
        return d - radius, J
    if rest is None:
        raise ValueError("arc: a rolling edge (rho > 0) needs the fingertip's rest position")
    theta, dth = tilt(_points_block(points, rest), delta, rho)
    u = points - np.asarray(delta, float) - np.column_stack([rho * theta, np.full_like(theta, rho)])
    d = np.linalg.norm(u, axis=1)
    e = u / d[:, None]  # d |u| / d u
    J = {"delta": -e - (rho * e[:, 0])[:, None] * dth["delta"],
         "radius": -np.ones((len(d), 1)),
         "rho": (-(e[:, 0] * theta + e[:, 1]))[:, None] - (rho * e[:, 0])[:, None] * dth["rho"]}
    return d - radius, J


def _points_block(points: np.ndarray, rest: np.ndarray) -> TipBlock:
    """Only the fingertip path of a TipBlock, for tilt()."""
    n = len(points)
    z = np.zeros(n)
    return TipBlock(z, np.zeros((n, 2)), points, np.asarray(rest, float), np.zeros((n, 2)), z, z, False, 0.0)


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
               gravity: float, arm_shift: float = 0.0, rho: float = 0.0) -> tuple[np.ndarray, dict]:
    """A trial's (or pooled trials') observed amplitudes phi = (A, B) = (m g x_arm, m g h) [N m]
    against the object's: g (m x_arm, m h) - phi, x_arm = x_c or width - x_c plus arm_shift [m]
    (x_c and the width from the side faces, the contact inset under the object), h = z_c - rho
    the CoM's height above the centre of the edge's rounding (rho = 0: above the table)."""
    g = gravity
    x_arm = (width - x_c if far_edge else x_c) + arm_shift
    h = z_c - rho
    r = np.array([g * m * x_arm - phi[0], g * m * h - phi[1]])
    J = {"m": np.array([[g * x_arm], [g * h]]),
         "x_c": np.array([[-g * m if far_edge else g * m], [0.0]]),
         "z_c": np.array([[0.0], [g * m]]),
         "width": np.array([[g * m if far_edge else 0.0], [0.0]])}
    return r, J
