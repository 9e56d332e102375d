"""A world-fixed finger's skid taken out of the fingertip path.

The contact point stays under the ball while the face turns, so relative to the object it moves
along the face by s = -f r theta (away from the edge; f in [0, 1]: 0 a pad that rolls fully, 1 a
rigid ball). The ball centre then sits at the object-fixed point plus s along the face, and its
angle about the pivot lags the object's by about f r / R. Moving every fingertip sample back by
f r theta along the face gives the object-fixed path the tilt and the arc assume."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from fgtip.preprocess.tip import PreparedTrial


def without_skid(p: PreparedTrial, frac: float, radius: float) -> PreparedTrial:
    """p with its fingertip samples (tilt regressors and arc points) corrected for a skid of
    frac * radius * theta, theta about the initial pivot."""
    if frac == 0.0:
        return p

    def corrected(q: np.ndarray) -> np.ndarray:
        # the skid is f r theta of the object's tilt, which the corrected path gives: iterate (a
        # short arc's circle fit turns a 0.03 mm spiral into a 0.7 mm pivot error)
        out = q
        for _ in range(4):
            u = out - p.delta0
            theta = np.arctan2(u[:, 0], u[:, 1]) - np.arctan2(*(p.block.tip_q_rest - p.delta0))
            face = np.column_stack([np.cos(theta), -np.sin(theta)])  # x_O turned with the object
            out = q + (frac * radius * theta)[:, None] * face
        return out
    block = replace(p.block, tip_q=corrected(p.block.tip_q))
    return replace(p, block=block, arc_points=corrected(p.arc_points))
