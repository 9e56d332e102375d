"""Tilt from proprioception: the fingertip turns rigidly with the object about the pivot."""
from __future__ import annotations

import numpy as np


def plane_angle(pivot_q: np.ndarray) -> np.ndarray:
    """Angle [rad] of points in the tipping plane, measured from z_O towards x_O, so that a
    rotation by +theta about y_O adds theta. pivot_q: shape=(N, 2) (x_O, z_O) from the pivot [m]."""
    return np.arctan2(pivot_q[..., 0], pivot_q[..., 1])


def tilt_from_fingertip(pivot_q: np.ndarray, pivot_q_rest: np.ndarray) -> np.ndarray:
    """Object tilt theta [rad] from fingertip positions and the rest position (both relative to the
    pivot, (x_O, z_O) [m]); wrapped to (-pi, pi]."""
    d = plane_angle(pivot_q) - plane_angle(pivot_q_rest)
    return (d + np.pi) % (2 * np.pi) - np.pi


def fit_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Algebraic (Kasa) circle fit to shape=(N, 2) points; returns (centre (2,), radius) [m].
    Used for initial values; the graph refines the pivot with the arc factor."""
    x, z = points[:, 0], points[:, 1]
    mx, mz = x.mean(), z.mean()
    u, v = x - mx, z - mz  # centring keeps the normal equations well conditioned
    A = np.column_stack([u, v, np.ones_like(u)])
    sol, *_ = np.linalg.lstsq(A, -(u * u + v * v), rcond=None)
    cu, cv = -sol[0] / 2, -sol[1] / 2
    r = np.sqrt(max(cu * cu + cv * cv - sol[2], 0.0))
    return np.array([cu + mx, cv + mz]), float(r)


def axis_from_arc(base_p_tip: np.ndarray, axis_prior: np.ndarray) -> tuple[np.ndarray, float]:
    """Pivot axis y_O from the fingertip's motion while tipping: the arc lies in the plane normal
    to the true axis, so its horizontal motion runs along x_O. base_p_tip: shape=(N, 2+) positions
    in {B} [m]. Returns (horizontal unit axis signed like axis_prior, horizontal travel SD [m])."""
    xy = base_p_tip[:, :2] - base_p_tip[:, :2].mean(axis=0)
    _, s, vt = np.linalg.svd(xy, full_matrices=False)
    x_dir = vt[0]
    axis = np.array([x_dir[1], -x_dir[0], 0.0])  # z x x_O, up to sign
    if axis[:2] @ axis_prior[:2] < 0:
        axis = -axis
    return axis, float(s[0] / np.sqrt(len(xy)))
