"""The fingertip pad's compliance. The robot's kinematics report where the ball centre would be
on a rigid finger; a compliant pad lets the ball sit off that point by the load over the pad's
stiffness. The ball is what rolls with the object, so the arc (tilt and pivot) must use it: a
1 mm press deflection that varies along the arc biased z_c by 4 % in the sim cell."""
from __future__ import annotations

import numpy as np


def deflected_tip(base_t_tip: np.ndarray, base_R_sensor: np.ndarray, f_S: np.ndarray,
                  compliance_m_per_N: float) -> np.ndarray:
    """Ball centre in {B} under the load: the reported point plus compliance times the force
    the environment applies on the tool (an isotropic pad). base_t_tip shape=(N, 3) [m],
    base_R_sensor shape=(N, 3, 3), f_S shape=(N, 3) [N] in {S}; returns shape=(N, 3) [m]."""
    if compliance_m_per_N == 0.0:
        return base_t_tip
    return base_t_tip + compliance_m_per_N * np.einsum("nij,nj->ni", base_R_sensor, f_S)
