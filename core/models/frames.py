"""Frames {B}, {S}, {O} and the adjoint map of a wrench to the pivot (docs/design.md, "Frames and signs")."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from core.models.vec3 import cross

Z_UP = np.array([0.0, 0.0, 1.0])


def pivot_R_base_from_axis(axis: np.ndarray) -> np.ndarray:
    """pivot_R_base for a pivot whose edge direction is y_O = axis (made horizontal), z_O up,
    x_O = y_O x z_O. shape=(3, 3); rows are x_O, y_O, z_O in {B}."""
    y = np.array([axis[0], axis[1], 0.0])
    y /= np.linalg.norm(y)
    x = cross(y, Z_UP)
    return np.vstack([x, y, Z_UP])


def rotation_matrices(q_xyzw: np.ndarray) -> np.ndarray:
    """shape=(N, 4) quaternions x, y, z, w -> shape=(N, 3, 3)."""
    return Rotation.from_quat(np.atleast_2d(q_xyzw)).as_matrix()


def base_pose_sensor(base_t_tip: np.ndarray, base_R_tip: np.ndarray,
                     tip_t_sensor: np.ndarray, tip_R_sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """base_T_sensor = base_T_tip * tip_T_sensor. Returns (base_R_sensor (N,3,3), base_p_sensor (N,3))."""
    base_R_sensor = base_R_tip @ tip_R_sensor
    base_p_sensor = base_t_tip + base_R_tip @ tip_t_sensor
    return base_R_sensor, base_p_sensor


def wrench_on_object(wrench_S: np.ndarray, pivot_R_sensor: np.ndarray,
                     pivot_p_sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Load the tool applies on the object, in {O}, about the origin of {O}.

    wrench_S: shape=(N, 6) load the environment applies to the tool in {S} about {S} [N, N m].
    pivot_R_sensor: shape=(N, 3, 3) or (3, 3). pivot_p_sensor: shape=(N, 3) [m].
    f_O = -R f_S;  tau_O = -(R tau_S + p x R f_S). Returns (f_O (N,3) [N], tau_O (N,3) [N m]).
    """
    R = np.broadcast_to(pivot_R_sensor, (len(wrench_S), 3, 3))
    f_in_O = np.einsum("nij,nj->ni", R, wrench_S[:, :3])
    t_in_O = np.einsum("nij,nj->ni", R, wrench_S[:, 3:])
    return -f_in_O, -(t_in_O + cross(pivot_p_sensor, f_in_O))
