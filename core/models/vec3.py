"""Cross products of 3-vectors for the per-sample paths. numpy 2's np.cross spends most of a
call normalising axes (~20-50 us on one pair, whatever the size); this is the same formula
(a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0), element for element the same numbers."""
from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, shapes (..., 3) broadcast together -> (..., 3)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)
