"""Phase segmentation from the state column, lift-off, and out-of-contact windows."""
from __future__ import annotations

import numpy as np

from core.trial.records import STATE_PULL, STATE_RETURN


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


def rest_mask(state: np.ndarray) -> np.ndarray:
    """The rest: the hold run (state 2) just before the first pull. A hold after the pull started
    (a dwell at the top of the arc, as the public release logs at the reversal) is not the rest:
    the object is tilted there."""
    from core.trial.records import STATE_HOLD
    pulls = np.flatnonzero(state == STATE_PULL)
    end = int(pulls[0]) if len(pulls) else len(state)
    out = np.zeros(len(state), bool)
    runs = [(a, b) for st, a, b in segments(state[:end]) if st == STATE_HOLD]
    if runs:
        a, b = runs[-1]
        out[a:b] = True
    return out


def stationary_mask(t: np.ndarray, q: np.ndarray, moving: np.ndarray, frac: float,
                    window_s: float = 0.1) -> np.ndarray:
    """Samples of the moving phases where the fingertip (q: shape=(N, 2) [m]) goes slower than frac
    of its median speed there, over window_s: a dwell or a reversal, where the table's and the
    finger's friction can hold any moment between the pull's and the return's."""
    if moving.sum() < 10:
        return np.zeros(len(t), bool)
    v = np.linalg.norm(np.gradient(q, t, axis=0), axis=1)
    n = max(1, int(round(window_s / float(np.median(np.diff(t))))))
    v = np.convolve(v, np.ones(n) / n, mode="same")
    return moving & (v < frac * float(np.median(v[moving])))
