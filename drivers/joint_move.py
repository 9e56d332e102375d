"""What every driver checks of a joint move before it starts (the Robot.move_joints contract)."""
from __future__ import annotations

import numpy as np

from core.models import irb120 as K
from drivers.errors import JointLimitError


def checked_joint_move(q, speed: float) -> np.ndarray:
    """q (shape=(6,) [rad]) as an array; ValueError for a speed that is not positive,
    JointLimitError for a target outside the joint limits."""
    q = np.asarray(q, float)
    if not speed > 0:
        raise ValueError(f"joint speed must be positive, not {speed}")
    if np.any(q <= K.LOWER) or np.any(q >= K.UPPER):
        raise JointLimitError(f"joint target {np.round(np.degrees(q), 1).tolist()} deg outside the limits")
    return q
