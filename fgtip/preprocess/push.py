"""A Mode 1 push -> the slip-onset force measurement (tangential force, downward force, SE)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.errors import DataQualityError
from core.models.filters import median_savgol
from core.models.frames import base_pose_sensor, rotation_matrices
from core.models.phases import rest_mask
from core.models.slip_onset import find_knee
from core.trial.records import STATE_PUSH, ObjectMeta, PoseStream, Push
from fgtip.preprocess.noise_scale import integrated_autocorrelation_time
from fgtip.preprocess.sync import sync
from fgtip.settings import EstimatorSettings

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


def prepare_push(push: Push, meta: ObjectMeta, settings: EstimatorSettings,
                 base_q_tip: np.ndarray | None = None) -> SlipMeasurement:
    """The slip-onset force of a push. Without a pose stream (push.pose None) the fingertip's
    orientation is meta.push_base_q_tip, else base_q_tip (the caller's: the first trial's rest)."""
    name = f"{push.source}: push"
    if push.pose is not None:
        t, ft, fdown, pushing, u = _along_push(push, meta, name)
    else:
        q = meta.push_base_q_tip if meta.push_base_q_tip is not None else base_q_tip
        if q is None:
            raise DataQualityError(f"{name}_ft: no push_pose and no orientation for the sensor (meta.json "
                                   f"push_base_q_tip, or a trial's rest pose)")
        t, ft, fdown, pushing, u = _along_force(push, meta, q, name)
    a, b, threshold = contact_run(ft, pushing, settings.quiet_force_N)
    if b - a < 100:
        raise DataQualityError(f"{name}_ft: fx,fy,fz: no contact force above {threshold:.3g} N while pushing")
    if push.pose is None:  # no retract state marks the release: end where the force leaves the plateau
        b = release_start(ft, a, b)
    warnings = list(push.warnings)
    windows = out_of_contact_windows(t, ft, a, b)
    if not windows:
        warnings.append("push: no out-of-contact samples before or after the push: F/T bias not measured, "
                        "mu_t's SD includes the tare prior")
    bias = bias_line(t, np.column_stack([ft, fdown]), windows, settings.tare_offset_prior_force_N)
    corr = bias.at(t)
    ft, fdown = ft - corr[:, 0], fdown - corr[:, 1]
    dt = float(np.median(np.diff(t)))
    a = max(0, a - int(0.1 / dt))  # take in the foot of the ramp below the contact threshold
    knee = find_knee(t[a:b], ft[a:b])
    k0 = a + knee.index
    plateau = np.arange(k0 + int(0.1 / dt), b)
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
    slope_se = math.sqrt(cov[1, 1] + bias.slope_var)  # the bias line's slope error tilts the plateau too
    change = abs(coef[1]) * float(tt[-1] - tt[0])
    if abs(coef[1]) > 4 * slope_se and change > 0.01 * abs(coef[0]):
        # The force keeps changing while sliding (clearly, and by more than 1 %): take the level at
        # the onset, not a late average. A chance slope is not enough: its intercept is off with it.
        f_t, f_t_sd = float(coef[0]), math.sqrt(cov[0, 0])
        warnings.append(f"push: sliding force drifts at {coef[1]:+.3f} N/s; mu_t uses the level at slip onset")
    else:
        f_t, f_t_sd = float(y.mean()), sigma * math.sqrt(kappa / len(y))
    if knee.ramp_slope <= 0:
        raise DataQualityError(f"{name}_ft: the tangential force does not rise before the plateau; no slip onset")
    f_t_sd = max(math.sqrt(f_t_sd ** 2 + bias.var_of_mean(t[plateau])), F_T_SD_FLOOR)
    return SlipMeasurement(f_t=f_t, f_t_sd=f_t_sd, f_down=float(fdown[plateau].mean()), knee_t=knee.t,
                           direction=u, t=t - t[0], tangential=ft, plateau_slope=float(coef[1]), n_plateau=len(y),
                           warnings=tuple(warnings))


def _along_push(push: Push, meta: ObjectMeta, name: str):
    """(t, tangential force along the fingertip's travel, downward force, pushing mask, direction)."""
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
    return s.t, f_obj @ u, -f_obj[:, 2], pushing, u


def _along_force(push: Push, meta: ObjectMeta, base_q_tip: np.ndarray, name: str):
    """The same from the F/T alone, the sensor's orientation held at base_q_tip: the push direction
    is the horizontal force's, from the file's first 0.2 s (out of contact) to its strongest fifth."""
    t, w = push.ft.t, push.ft.wrench
    if len(t) < 200:
        raise DataQualityError(f"{name}_ft: fewer than 200 samples")
    base_R_sensor = rotation_matrices(base_q_tip)[0] @ rotation_matrices(meta.tip_q_sensor)[0]
    f_obj = -w[:, :3] @ base_R_sensor.T
    h = f_obj[:, :2]
    n0 = max(20, int(0.2 / float(np.median(np.diff(t)))))
    h0 = np.median(h[:n0], axis=0)
    mag = np.linalg.norm(h - h0, axis=1)
    top = mag >= np.percentile(mag, 80)
    d = np.median(h[top], axis=0) - h0
    if np.linalg.norm(d) < 1e-6:
        raise DataQualityError(f"{name}_ft: fx,fy: no horizontal force while pushing")
    u = np.r_[d / np.linalg.norm(d), 0.0]
    return t, f_obj @ u, -f_obj[:, 2], np.ones(len(t), bool), u


def rest_orientation(pose: PoseStream) -> np.ndarray | None:
    """Mean fingertip orientation (x, y, z, w) over a trial's rest hold, or None without one."""
    rest = rest_mask(pose.state)
    if not rest.any():
        return None
    q = pose.base_q_tip[rest]
    q = q * np.sign(q @ q[0])[:, None]
    m = q.mean(axis=0)
    return m / np.linalg.norm(m)


def release_start(ft: np.ndarray, a: int, b: int, frac: float = 0.9) -> int:
    """The last sample of the contact run [a, b) whose smoothed force is still within frac of the
    sliding level (the median of the run's middle half): without a pose stream the run would
    take in the release ramp, whose falling force biased the sliding level low by 1-2 %."""
    smooth = median_savgol(ft[a:b], median_window=5, sg_window=25, sg_order=2)
    n = b - a
    level = float(np.median(smooth[n // 4: 3 * n // 4]))
    keep = np.flatnonzero(smooth >= frac * level)
    return a + int(keep[-1]) + 1 if len(keep) else b


def contact_run(ft: np.ndarray, pushing: np.ndarray, quiet_force_N: float) -> tuple[int, int, float]:
    """(start, stop, threshold) of the longest run of pushing samples whose smoothed tangential
    force is above a fraction of the sliding force: the push itself. Smoothing and the longest run
    keep single noise excursions of a light object's small force from counting as contact."""
    smooth = median_savgol(ft, median_window=5, sg_window=25, sg_order=2)
    threshold = min(quiet_force_N, 0.3 * float(np.percentile(smooth[pushing], 95)))
    above = np.r_[False, pushing & (smooth > threshold), False]
    edges = np.flatnonzero(np.diff(above.astype(int)))
    starts, stops = edges[::2], edges[1::2]
    if len(starts) == 0:
        return 0, 0, threshold
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k]), threshold


def contact_span(t, ft, a: int, b: int, min_n: int = 50) -> tuple[int, int, int]:
    """(leaves, settles, n0): where the smoothed tangential force leaves the level of the file's
    first 0.2 s (within 5 SD) on its way up to the threshold crossing a, and where it is back at
    the level of the last 0.2 s after b. Both are found by walking from the contact outwards, so
    a noise excursion far from the contact does not cut the windows. The contact threshold alone
    would take in the ends of the force ramps."""
    n0 = max(min_n, int(0.2 / float(np.median(np.diff(t)))))
    smooth = median_savgol(ft, median_window=5, sg_window=25, sg_order=2)

    def baseline(x):
        level = np.median(x)
        return level, 1.4826 * np.median(np.abs(x - level)) + 1e-9
    leaves, settles = a, b
    if a >= n0:  # back from the crossing while the ramp is still off the baseline
        level, sd = baseline(smooth[:n0])
        quiet = np.abs(smooth[:a] - level) < 5 * sd
        leaves = a - int(np.argmax(quiet[::-1])) if quiet.any() else 0
    if len(ft) - b >= n0:  # on from the end of contact until the release ramp reaches the baseline
        level, sd = baseline(smooth[-n0:])
        quiet = np.abs(smooth[b:] - level) < 5 * sd
        settles = b + int(np.argmax(quiet)) if quiet.any() else len(ft)
    return leaves, settles, n0


def out_of_contact_windows(t, ft, a: int, b: int, min_n: int = 50) -> list[np.ndarray]:
    """Index windows before the contact and after the release, a margin away from them."""
    leaves, settles, n0 = contact_span(t, ft, a, b, min_n)
    margin = n0 // 4
    out = [np.arange(0, max(0, leaves - margin)) if a >= n0 else np.arange(0),
           np.arange(min(len(ft), settles + margin), len(ft)) if len(ft) - b >= n0 else np.arange(0)]
    return [w for w in out if len(w) >= min_n]


@dataclass(frozen=True)
class BiasLine:
    """F/T bias of some force columns as a straight line through the means of two windows (a
    constant with one, zero with none); only column 0's SEs are kept (the tangential force)."""

    t0: float
    t1: float
    m0: np.ndarray
    m1: np.ndarray
    se0: float  # [N] SE of column 0's mean in each window
    se1: float

    def weight(self, t) -> np.ndarray:
        t = np.atleast_1d(t)
        return np.zeros_like(t, dtype=float) if self.t1 == self.t0 else (t - self.t0) / (self.t1 - self.t0)

    def at(self, t) -> np.ndarray:
        w = self.weight(t)[:, None]
        return (1 - w) * self.m0 + w * self.m1

    def var_of_mean(self, t) -> float:
        """Variance [N^2] of the bias error averaged over the times t (column 0)."""
        w = float(np.mean(self.weight(t)))
        return (1 - w) ** 2 * self.se0 ** 2 + w ** 2 * self.se1 ** 2

    @property
    def slope_var(self) -> float:
        return 0.0 if self.t1 == self.t0 else (self.se0 ** 2 + self.se1 ** 2) / (self.t1 - self.t0) ** 2


def bias_line(t, y, windows, prior_sd: float) -> BiasLine:
    if not windows:
        z = np.zeros(y.shape[1])
        return BiasLine(0.0, 0.0, z, z, prior_sd, prior_sd)
    means = [y[w].mean(axis=0) for w in windows]
    ses = [float(y[w, 0].std(ddof=1) / math.sqrt(len(w))) for w in windows]
    tc = [float(t[w].mean()) for w in windows]
    if len(windows) == 1:
        return BiasLine(tc[0], tc[0], means[0], means[0], ses[0], ses[0])
    return BiasLine(tc[0], tc[1], means[0], means[1], ses[0], ses[1])
