"""The paper's pre-filter: running median (spikes) then Savitzky-Golay (noise)."""
from __future__ import annotations

import numpy as np


def median_savgol(x: np.ndarray, median_window: int = 5, sg_window: int = 51, sg_order: int = 3) -> np.ndarray:
    """Filter along axis 0. Windows are in samples (odd); they shrink for short signals."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    mw = min(median_window, n if n % 2 else n - 1)
    if mw > 1:
        from scipy.ndimage import median_filter  # here too: scipy.ndimage takes 0.3 s to import

        size = (mw,) + (1,) * (x.ndim - 1)
        x = median_filter(x, size=size, mode="nearest")
    sw = min(sg_window, n if n % 2 else n - 1)
    if sw > sg_order + 1:
        from scipy.signal import savgol_filter  # here: importing scipy.signal costs every CLI 1.3 s

        x = savgol_filter(x, sw, sg_order, axis=0, mode="interp")
    return x
