"""How an arm gets the finger off the work after a fault or an interrupt: RETREAT_M along the load
the environment puts on the finger (away from a contact), straight up without one, at
RETREAT_SPEED_M_S. Shared by the real cell's EgmArm (its EGM loop runs it, period by period) and
the sim's SimRobot."""
from __future__ import annotations

import numpy as np

RETREAT_M, RETREAT_SPEED_M_S = 0.030, 0.020
CONTACT_N = 3.0  # under it, no contact: the tool weight's residual after the wrist turns


def retreat_direction(base_f_env: np.ndarray | None) -> np.ndarray:
    """Unit direction in {B}: along base_f_env (the environment's force on the tool [N]) when it
    is a contact, else up."""
    if base_f_env is not None and np.linalg.norm(base_f_env) > CONTACT_N:
        return np.asarray(base_f_env, float) / np.linalg.norm(base_f_env)
    return np.array([0.0, 0.0, 1.0])
