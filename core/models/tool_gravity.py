"""The tool's own weight as the F/T sensor sees it. A tare removes it at the tare's orientation;
when the wrist turns afterwards (a finger pitched with the arc) the change must come off too."""
from __future__ import annotations

import numpy as np

from core.models.vec3 import cross


def gravity_wrench_in_sensor(sensor_R_base: np.ndarray, mass: float, com_S: np.ndarray,
                             g: float) -> np.ndarray:
    """Load the tool's weight applies at the sensor, in {S} about its origin.
    sensor_R_base: shape=(N, 3, 3); returns shape=(N, 6) [N, N m]."""
    f = sensor_R_base @ np.array([0.0, 0.0, -mass * g])
    return np.column_stack([f, cross(com_S, f)])


def untare_orientation_change(wrench_S: np.ndarray, base_R_sensor: np.ndarray, mass: float, com_S: np.ndarray,
                              g: float, tare_index: int = 0) -> np.ndarray:
    """Readings tared at sample tare_index, with the weight's change since then removed."""
    if mass == 0.0:
        return wrench_S
    sensor_R_base = np.transpose(base_R_sensor, (0, 2, 1))
    G = gravity_wrench_in_sensor(sensor_R_base, mass, com_S, g)
    return wrench_S - (G - G[tare_index])
