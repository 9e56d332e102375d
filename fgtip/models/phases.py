"""Phase segmentation from the state column, lift-off, and out-of-contact windows."""
from __future__ import annotations

import numpy as np

from fgtip.trial.records import STATE_PULL, STATE_RETURN


def segments(state: np.ndarray) -> list[tuple[int, int, int]]:
    """Contiguous runs of equal state as (state, start, stop) with stop exclusive."""
    if len(state) == 0:
        return []
    cut = np.flatnonzero(np.diff(state)) + 1
    starts = np.r_[0, cut]
    stops = np.r_[cut, len(state)]
    return [(int(state[a]), int(a), int(b)) for a, b in zip(starts, stops)]


def lifted_mask(theta: np.ndarray, state: np.ndarray, theta_on: float) -> np.ndarray:
    """Samples of the pull and return phases with the object off its full base (theta > theta_on).
    Before lift-off the table carries part of the load and the moment balance does not hold."""
    return np.isin(state, (STATE_PULL, STATE_RETURN)) & (theta > theta_on)


def quiet_runs(force_norm: np.ndarray, threshold: float, min_len: int) -> list[tuple[int, int]]:
    """Runs (start, stop) of at least min_len samples with |f| below threshold: out of contact."""
    quiet = force_norm < threshold
    runs, start = [], None
    for i, q in enumerate(np.r_[quiet, False]):
        if q and start is None:
            start = i
        elif not q and start is not None:
            if i - start >= min_len:
                runs.append((start, i))
            start = None
    return runs
