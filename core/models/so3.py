"""Single-rotation conversions for the 250 Hz control paths. scipy's Rotation costs ~40 us per
call on one matrix (array-API dispatch), which made the sim's servo loop slower than real
time; these are a few us. Batch conversions stay with scipy (core.models.frames)."""
from __future__ import annotations

import math

import numpy as np


def rot_about_unit_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by angle [rad] about a unit axis, shape=(3, 3)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix (Shepperd's method: the
    largest diagonal term picks the well-conditioned branch). shape=(4,)."""
    M = R.tolist() if isinstance(R, np.ndarray) else R  # Python floats: numpy's element access is ~10x slower
    tr = M[0][0] + M[1][1] + M[2][2]
    d = (M[0][0], M[1][1], M[2][2], tr)
    i = d.index(max(d))
    if i == 3:
        w = math.sqrt(max(1.0 + tr, 0.0)) / 2
        q = np.array([(M[2][1] - M[1][2]) / (4 * w), (M[0][2] - M[2][0]) / (4 * w), (M[1][0] - M[0][1]) / (4 * w), w])
    else:
        j, k = (i + 1) % 3, (i + 2) % 3
        v = math.sqrt(max(1.0 + M[i][i] - M[j][j] - M[k][k], 0.0)) / 2
        q = np.empty(4)
        q[i] = v
        q[j] = (M[j][i] + M[i][j]) / (4 * v)
        q[k] = (M[k][i] + M[i][k]) / (4 * v)
        q[3] = (M[k][j] - M[j][k]) / (4 * v)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def rotvec_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix, shape=(3,)."""
    q = quat_xyzw_from_matrix(R)
    s = np.linalg.norm(q[:3])
    if s < 1e-12:
        return 2.0 * q[:3]  # first order: angle ~ 2 |q_xyz|
    return q[:3] * (2.0 * math.atan2(s, q[3]) / s)


def matrix_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w), normalised first. shape=(3, 3)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
