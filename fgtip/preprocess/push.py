"""A Mode 1 push -> the slip-onset force measurement (tangential force, downward force, SE)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fgtip.errors import DataQualityError
from fgtip.graph.noise_scale import integrated_autocorrelation_time
from fgtip.models.frames import base_pose_sensor, rotation_matrices
from fgtip.models.filters import median_savgol
from fgtip.models.slip_onset import find_knee
from fgtip.preprocess.sync import sync
from fgtip.settings import EstimatorSettings
from fgtip.trial.records import STATE_PUSH, ObjectMeta, Push


F_T_SD_FLOOR = 1e-4  # [N] keeps noise-free (debug) data well conditioned


@dataclass(frozen=True)
class SlipMeasurement:
    f_t: float  # tangential force at slip onset [N]
    f_t_sd: float  # its standard error [N]
    f_down: float  # downward applied force while sliding [N]
    knee_t: float  # slip onset time [s]
    direction: np.ndarray  # shape=(3,) push direction in {B}
    t: np.ndarray  # trace for reports: time [s] ...
    tangential: np.ndarray  # ... and tangential force [N]
    plateau_slope: float  # [N/s]
    n_plateau: int
    warnings: tuple[str, ...] = ()


def prepare_push(push: Push, meta: ObjectMeta, settings: EstimatorSettings) -> SlipMeasurement:
    name = f"{push.source}: push"
    s = sync(push.ft, push.pose)
    pushing = s.state == STATE_PUSH
    if pushing.sum() < 100:
        raise DataQualityError(f"{name}_pose: state: fewer than 100 samples in the push state (6)")
    p = s.base_t_tip[pushing]
    travel = p[-1] - p[0]
    travel[2] = 0.0
    if np.linalg.norm(travel) < 1e-3:
        raise DataQualityError(f"{name}_pose: x,y: the fingertip moved < 1 mm while pushing")
    u = travel / np.linalg.norm(travel)
    base_R_sensor, _ = base_pose_sensor(s.base_t_tip, rotation_matrices(s.base_q_tip),
                                        meta.tip_t_sensor, rotation_matrices(meta.tip_q_sensor)[0])
    f_obj = -np.einsum("nij,nj->ni", base_R_sensor, s.wrench[:, :3])  # load on the object in {B}
    ft = f_obj @ u
    fdown = -f_obj[:, 2]
    t = s.t
    idx = np.flatnonzero(pushing)
    # Contact: a fraction of the sliding force, so light, slippery objects count too.
    threshold = min(settings.quiet_force_N, 0.3 * float(np.percentile(ft[idx], 95)))
    contact = idx[ft[idx] > threshold]
    if len(contact) < 100:
        raise DataQualityError(f"{name}_ft: fx,fy,fz: no contact force above {threshold:.3g} N while pushing")
    a, b = contact[0], contact[-1] + 1
    warnings = list(push.warnings)
    bias, bias_var = bias_line(t, np.column_stack([ft, fdown]), out_of_contact_windows(t, ft, a, b))
    if bias is None:
        warnings.append("push: no out-of-contact samples before or after the push: F/T bias not measured, "
                        "mu_t's SD includes the tare prior")
        bias = lambda tt: np.zeros((len(np.atleast_1d(tt)), 2))
        bias_var = lambda tt: np.full(len(np.atleast_1d(tt)), settings.tare_offset_prior_force_N ** 2)
    corr = bias(t)
    ft, fdown = ft - corr[:, 0], fdown - corr[:, 1]
    a = contact_span(t, ft, a, b)[0]  # the window starts where the force starts to rise
    knee = find_knee(t[a:b], ft[a:b])
    k0 = a + knee.index
    dt = float(np.median(np.diff(t)))
    plateau = np.arange(k0 + int(0.1 / dt), b)
    plateau = plateau[ft[plateau] > 0.5 * knee.level]
    if len(plateau) < 50:
        raise DataQualityError(f"{name}_ft: no sliding plateau after the slip onset at t={knee.t:.2f} s")
    y = ft[plateau]
    tt = t[plateau] - t[k0]
    A = np.column_stack([np.ones_like(tt), tt])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    sigma = float(np.std(res, ddof=2))
    kappa = integrated_autocorrelation_time(res)
    cov = sigma ** 2 * kappa * np.linalg.inv(A.T @ A)
    slope_se = math.sqrt(cov[1, 1])
    if abs(coef[1]) > 3 * slope_se:
        # The force keeps changing while sliding: take the level at the onset, not a late average.
        f_t, f_t_sd = float(coef[0]), math.sqrt(cov[0, 0])
        warnings.append(f"push: sliding force drifts at {coef[1]:+.3f} N/s; mu_t uses the level at slip onset")
    else:
        f_t, f_t_sd = float(y.mean()), sigma * math.sqrt(kappa / len(y))
    if knee.ramp_slope <= 0:
        raise DataQualityError(f"{name}_ft: the tangential force does not rise before the plateau; no slip onset")
    f_t_sd = max(math.sqrt(f_t_sd ** 2 + float(np.mean(bias_var(t[plateau])))), F_T_SD_FLOOR)
    return SlipMeasurement(f_t=f_t, f_t_sd=f_t_sd, f_down=float(fdown[plateau].mean()), knee_t=knee.t,
                           direction=u, t=t - t[0], tangential=ft, plateau_slope=float(coef[1]), n_plateau=len(y),
                           warnings=tuple(warnings))


def contact_span(t, ft, a: int, b: int, min_n: int = 50) -> tuple[int, int, int]:
    """(leaves, settles, n0): the sample where the smoothed tangential force leaves the level of
    the file's first 0.2 s (within 5 SD) before the threshold crossing a, and the one from which
    it stays at the level of the last 0.2 s after b. The contact threshold alone would cut off
    the ends of the force ramps."""
    n0 = max(min_n, int(0.2 / float(np.median(np.diff(t)))))
    smooth = median_savgol(ft, median_window=5, sg_window=25, sg_order=2)

    def baseline(x):
        level = np.median(x)
        return level, 1.4826 * np.median(np.abs(x - level)) + 1e-9
    leaves, settles = a, b
    if a >= n0:
        level, sd = baseline(smooth[:n0])
        off = np.abs(smooth[:a] - level) >= 5 * sd
        leaves = int(np.argmax(off)) if off.any() else a
    if len(ft) - b >= n0:
        level, sd = baseline(smooth[-n0:])
        off = np.abs(smooth[b:] - level) >= 5 * sd
        settles = b + len(off) - int(np.argmax(off[::-1])) if off.any() else b
    return leaves, settles, n0


def out_of_contact_windows(t, ft, a: int, b: int, min_n: int = 50) -> list[np.ndarray]:
    """Index windows before the contact and after the release, a margin away from them."""
    leaves, settles, n0 = contact_span(t, ft, a, b, min_n)
    margin = n0 // 4
    out = [np.arange(0, max(0, leaves - margin)) if a >= n0 else np.arange(0),
           np.arange(min(len(ft), settles + margin), len(ft)) if len(ft) - b >= n0 else np.arange(0)]
    return [w for w in out if len(w) >= min_n]


def bias_line(t, y, windows):
    """F/T bias of the columns of y as a straight line in time through the windows' means (a
    constant with one window). Returns (bias(t) -> (n, k), variance(t) -> (n,) of column 0), or
    (None, None) without windows."""
    if not windows:
        return None, None
    means = [y[w].mean(axis=0) for w in windows]
    ses = [y[w, 0].std(ddof=1) / math.sqrt(len(w)) for w in windows]
    tc = [float(t[w].mean()) for w in windows]
    if len(windows) == 1:
        return (lambda tt: np.tile(means[0], (len(np.atleast_1d(tt)), 1)),
                lambda tt: np.full(len(np.atleast_1d(tt)), ses[0] ** 2))
    (t0, t1), (m0, m1), (s0, s1) = tc, means, ses

    def weight(tt):
        return (np.atleast_1d(tt) - t0) / (t1 - t0)
    return (lambda tt: m0 + weight(tt)[:, None] * (m1 - m0),
            lambda tt: (1 - weight(tt)) ** 2 * s0 ** 2 + weight(tt) ** 2 * s1 ** 2)
