"""Quasistatic moment balance about the pivot axis while the object tips."""
from __future__ import annotations

import numpy as np


def gravity_moment(theta: np.ndarray, m: float, x_arm: float, z_c: float, g: float) -> np.ndarray:
    """Applied moment tau_O,y [N m] that balances gravity at tilt theta [rad]:
    m g (x_arm cos(theta) - z_c sin(theta)); x_arm [m] is the CoM's horizontal distance from the
    pivot edge at rest (x_c for the near edge, W - x_c for the far one), z_c [m] its height."""
    return m * g * (x_arm * np.cos(theta) - z_c * np.sin(theta))


def critical_angle(x_arm: float, z_c: float) -> float:
    """Tilt [rad] at which the CoM is above the edge: atan2(x_arm, z_c)."""
    return float(np.arctan2(x_arm, z_c))
