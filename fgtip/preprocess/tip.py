"""A press-and-pull trial -> the lifted samples, bias windows and initial values the graph needs."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.errors import DataQualityError
from core.models.filters import median_savgol
from core.models.frames import base_pose_sensor, pivot_R_base_from_axis, rotation_matrices, wrench_on_object
from core.models.pad_compliance import deflected_tip
from core.models.phases import lifted_mask, quiet_runs, rest_mask, segments, stationary_mask
from core.models.residuals import TipBlock, tilt
from core.models.tilt import axis_from_arc, fit_circle
from core.models.tool_gravity import untare_orientation_change
from core.trial.records import STATE_PULL, STATE_RETURN, Trial
from fgtip.preprocess.sync import sync
from fgtip.settings import EstimatorSettings


@dataclass(frozen=True)
class BiasWindow:
    """Mean sensor reading out of contact, seen in {O}: (f_x, f_z, tau_y)."""

    dt_tare: float  # [s] window centre since the tare
    mean: np.ndarray  # shape=(3,)
    sd_of_mean: np.ndarray  # shape=(3,)
    n: int


@dataclass(frozen=True)
class PivotFrame:
    """Stream quantities in the vision pivot frame {O} for the whole synced trial."""

    t: np.ndarray
    state: np.ndarray
    tau_y: np.ndarray  # applied moment about the vision pivot [N m]
    force_xz: np.ndarray  # applied force on the object (x_O, z_O) [N]
    tip_q: np.ndarray  # fingertip (x_O, z_O) [m]
    sensor_q: np.ndarray  # sensor origin (x_O, z_O) [m]
    reading_O: np.ndarray  # shape=(N, 3) sensor reading rotated into {O}: f_x, f_z, tau_y
    force_norm: np.ndarray  # shape=(N,) |f| of the raw reading [N]: contact or not


@dataclass(frozen=True)
class PreparedTrial:
    index: int
    block: TipBlock  # lifted samples, time-ordered
    arc_points: np.ndarray  # shape=(k, 2) fingertip at rest and while lifted
    bias_windows: tuple[BiasWindow, ...]
    segments: tuple[np.ndarray, ...]  # index arrays into block: contiguous pull / return runs
    far_edge: bool
    has_return: bool
    pivot_sd: float  # [m] the vision pivot's SD along x_O (and z_O unless pivot_sd_z)
    delta0: np.ndarray
    radius0: float
    sigma_tau0: float  # [N m] torque noise at rest (hold phase)
    sigma_arc0: float  # [m]
    theta_on: float
    max_tilt: float
    press_N: float  # mean downward press force in the hold phase [N], positive
    duration_s: float
    frame: PivotFrame
    frame_axis: np.ndarray  # y_O used (vision axis, or refined from the arc)
    vision_point: np.ndarray  # the vision pivot point in {B}, origin of {O}
    warnings: tuple[str, ...] = field(default_factory=tuple)
    pivot_sd_z: float | None = None  # [m] vertical, from the table plane (meta.json pivot.sd_z_m); None: pivot_sd


# Floors keep noise-free (debug) data well conditioned: far below any real sensor's noise.
SIGMA_TAU_FLOOR = 1e-4  # [N m]
SIGMA_ARC_FLOOR = 5e-6  # [m]
WINDOW_SD_FLOOR = np.array([1e-3, 1e-3, 2e-5])  # [N, N, N m] per sample, out of contact
AXIS_MIN_TRAVEL_M = 5e-3  # horizontal arc travel SD needed to trust the arc's axis
AXIS_MAX_CORRECTION_RAD = math.radians(10.0)


def refined_axis(state: np.ndarray, base_t_ball: np.ndarray, axis_vision: np.ndarray,
                 warnings: list[str]) -> np.ndarray:
    """The arc's axis when the arc is long enough and agrees with vision within 10 deg."""
    moving = np.isin(state, (STATE_PULL, STATE_RETURN))
    if moving.sum() < 50:
        return axis_vision
    axis, travel = axis_from_arc(base_t_ball[moving], axis_vision)
    if travel < AXIS_MIN_TRAVEL_M:
        return axis_vision
    angle = math.acos(min(1.0, abs(float(axis[:2] @ axis_vision[:2]) / np.linalg.norm(axis_vision[:2]))))
    if angle > AXIS_MAX_CORRECTION_RAD:
        warnings.append(f"the fingertip arc's axis differs from the vision pivot axis by "
                        f"{math.degrees(angle):.1f} deg; kept the vision axis (finger slip?)")
        return axis_vision
    return axis


def pivot_frame(trial: Trial, settings: EstimatorSettings,
                warnings: list[str] | None = None) -> tuple[np.ndarray, PivotFrame]:
    s = sync(trial.ft, trial.pose)
    meta = trial.meta
    base_R_tip = rotation_matrices(s.base_q_tip)
    base_R_sensor, base_p_sensor = base_pose_sensor(
        s.base_t_tip, base_R_tip, meta.tip_t_sensor, rotation_matrices(meta.tip_q_sensor)[0])
    raw = untare_orientation_change(s.wrench, base_R_sensor, meta.tool_mass, meta.tool_com, meta.gravity)
    # the ball that rolls with the object sits off the reported (rigid-finger) point on a pad
    base_t_ball = deflected_tip(s.base_t_tip, base_R_sensor, raw[:, :3], meta.pad_compliance)
    axis = refined_axis(s.state, base_t_ball, meta.pivot.axis, warnings if warnings is not None else [])
    pivot_R_base = pivot_R_base_from_axis(axis)
    pivot_R_sensor = pivot_R_base @ base_R_sensor
    pivot_p_sensor = (base_p_sensor - meta.pivot.point) @ pivot_R_base.T
    wrench = raw
    if settings.filter_fit:
        wrench = median_savgol(raw, settings.median_window, settings.sg_window, settings.sg_order)
    f_O, tau_O = wrench_on_object(wrench, pivot_R_sensor, pivot_p_sensor)
    tip_O = (base_t_ball - meta.pivot.point) @ pivot_R_base.T
    f_read = np.einsum("nij,nj->ni", pivot_R_sensor, raw[:, :3])
    t_read = np.einsum("nij,nj->ni", pivot_R_sensor, raw[:, 3:])
    return axis, PivotFrame(t=s.t, state=s.state, tau_y=tau_O[:, 1], force_xz=f_O[:, [0, 2]],
                      tip_q=tip_O[:, [0, 2]], sensor_q=pivot_p_sensor[:, [0, 2]],
                      reading_O=np.column_stack([f_read[:, 0], f_read[:, 2], t_read[:, 1]]),
                      force_norm=np.linalg.norm(s.wrench[:, :3], axis=1))


def bias_windows(fr: PivotFrame, settings: EstimatorSettings) -> list[BiasWindow]:
    """Out-of-contact runs touching the start or the end of the file."""
    dt = np.median(np.diff(fr.t))
    runs = quiet_runs(fr.force_norm, settings.quiet_force_N, int(settings.quiet_min_s / dt))
    margin = int(settings.quiet_margin_s / dt)
    out = []
    for a, b in runs:
        if a != 0 and b != len(fr.t):
            continue
        a2, b2 = (a, b - margin) if a == 0 else (a + margin, b)
        if b2 - a2 < 20:
            continue
        x = fr.reading_O[a2:b2]
        n = b2 - a2
        out.append(BiasWindow(dt_tare=float(fr.t[a2:b2].mean() - fr.t[0]), mean=x.mean(axis=0),
                              sd_of_mean=np.maximum(x.std(axis=0, ddof=1), WINDOW_SD_FLOOR) / math.sqrt(n), n=n))
    return out


def _runs(mask: np.ndarray) -> list[np.ndarray]:
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return []
    cut = np.flatnonzero(np.diff(idx) > 1) + 1
    return np.split(idx, cut)


def prepare_trial(trial: Trial, settings: EstimatorSettings) -> PreparedTrial:
    name = f"{trial.source}: trial {trial.index:02d}"
    warnings = list(trial.warnings)
    axis, fr = pivot_frame(trial, settings, warnings)
    if len(fr.t) < 10:
        raise DataQualityError(f"{name}: F/T and pose streams do not overlap in time")
    hold = rest_mask(fr.state)
    if hold.sum() < 10:
        raise DataQualityError(f"{name}: state: no hold phase (state 2) before the pull (state 3) to "
                               f"define the rest pose")
    press_N = -float(fr.force_xz[hold, 1].mean())
    contact_N = float(np.linalg.norm(fr.force_xz[hold].mean(axis=0)))  # a press, or a push on a side face
    if contact_N < settings.min_press_N:
        raise DataQualityError(f"{name}: fx, fz: no contact force measured in the hold phase ({contact_N:.3f} N "
                               f"< {settings.min_press_N} N): dead or untared F/T stream?")
    q_rest = fr.tip_q[hold].mean(axis=0)
    sigma_tau0 = float(max(np.std(fr.tau_y[hold]), SIGMA_TAU_FLOOR))
    moving = np.isin(fr.state, (STATE_PULL, STATE_RETURN))
    travel = np.linalg.norm(fr.tip_q - q_rest, axis=1)
    rest_scatter = float(np.linalg.norm(fr.tip_q[hold] - q_rest, axis=1).std()) + 1e-7
    arc_candidates = moving & (travel > max(20 * rest_scatter, 2e-4))
    if arc_candidates.sum() < 20:
        raise DataQualityError(f"{name}: pose: the fingertip barely moved in the pull phase; "
                               f"tilt range too small to separate x_c from z_c")
    pts = np.vstack([fr.tip_q[arc_candidates], q_rest[None, :]])
    centre, radius0 = fit_circle(pts)
    delta0 = centre  # vision pivot is the origin, so the fitted centre is the offset
    far_edge = trial.meta.edge == "far"
    # Regressors of the fit come smoothed: tilt from the fingertip path, and the force in the
    # pivot-offset term delta x f, whose per-sample noise is correlated with the noise of tau_y
    # (same F/T sample through the lever) and would bias delta (errors in variables).
    tilt_q = smooth_within_states(fr.tip_q, fr.state, fr.t, settings.tilt_smooth_s)
    force_xz = smooth_within_states(fr.force_xz, fr.state, fr.t, settings.tilt_smooth_s)
    block_all = TipBlock(tau_y=fr.tau_y, force_xz=force_xz, tip_q=tilt_q, tip_q_rest=q_rest,
                         sensor_q=fr.sensor_q, dt_tare=fr.t - fr.t[0],
                         sign=np.where(fr.state == STATE_RETURN, -1, 1), far_edge=far_edge,
                         gravity=trial.meta.gravity)
    theta, _ = tilt(block_all, delta0)
    sigma_theta = float(np.std(theta[hold]))
    theta_on = max(settings.theta_on_min_rad, settings.theta_on_noise_multiple * sigma_theta)
    # A dwell at the top (or a pause) inside the pull or return runs: friction holds any moment
    # there, so those samples leave the moment fit (a dwell logged as hold, state 2, is out already).
    dwell = stationary_mask(fr.t, tilt_q, moving, settings.dwell_speed_frac)
    lifted = lifted_mask(theta, fr.state, theta_on) & ~dwell
    n_lift = int(lifted.sum())
    backwards = lifted_mask(-theta, fr.state, theta_on)
    if backwards.sum() > max(n_lift, settings.min_lifted_samples):
        raise DataQualityError(
            f"{name}: pivot.axis: the pull turned the fingertip by {math.degrees(theta[backwards].min()):.1f} deg, "
            f"the wrong way about the pivot axis; the axis must make x_O = y_O x z point out of the "
            f"footprint over the tipping edge")
    span = float(np.ptp(theta[lifted])) if n_lift else 0.0
    if n_lift < settings.min_lifted_samples or span < settings.min_tilt_span_rad:
        raise DataQualityError(
            f"{name}: pose: tilt range {math.degrees(span):.2f} deg over {n_lift} lifted samples is too "
            f"small to separate x_c from z_c (need >= {math.degrees(settings.min_tilt_span_rad):.1f} deg)")
    n_return = int((lifted & (fr.state == STATE_RETURN)).sum())
    has_return = n_return >= settings.min_return_samples
    if not has_return:
        warnings.append(f"trial {trial.index:02d}: no return phase (state 4) with the object lifted: "
                        f"hysteresis not cancelled; b is bounded only by its prior "
                        f"({100 * settings.hysteresis_prior_frac:.0f} % of the balancing moment)")
    windows = bias_windows(fr, settings)
    if not any(w.dt_tare > 0.5 * (fr.t[-1] - fr.t[0]) for w in windows):
        warnings.append(f"trial {trial.index:02d}: no out-of-contact samples after the trial: "
                        f"F/T bias drift only bounded by its prior")
    idx = np.flatnonzero(lifted)
    block = block_all.take(idx)
    pos_in_block = np.full(len(fr.t), -1)
    pos_in_block[idx] = np.arange(len(idx))
    segs = tuple(pos_in_block[r] for r in _runs(lifted & (fr.state == STATE_PULL)) +
                 _runs(lifted & (fr.state == STATE_RETURN)))
    arc_points = np.vstack([fr.tip_q[hold][:: max(1, int(hold.sum()) // 100)], fr.tip_q[idx]])
    resid = np.linalg.norm(arc_points - delta0, axis=1) - radius0
    prepared = PreparedTrial(
        index=trial.index, block=block, arc_points=arc_points, bias_windows=tuple(windows),
        segments=segs, far_edge=far_edge, has_return=has_return,
        pivot_sd=trial.meta.pivot.sd_m, pivot_sd_z=trial.meta.pivot.sd_z_m,
        delta0=delta0, radius0=radius0, sigma_tau0=sigma_tau0,
        sigma_arc0=float(max(np.std(resid), SIGMA_ARC_FLOOR)), theta_on=theta_on, max_tilt=float(theta[lifted].max()),
        press_N=press_N, duration_s=float(fr.t[-1] - fr.t[0]), frame=fr, frame_axis=axis,
        vision_point=trial.meta.pivot.point, warnings=tuple(warnings))
    A, _ = moment_least_squares(prepared)
    if A <= 0:
        raise DataQualityError(f"{name}: tx..tz: the applied moment about the pivot while tipping is not "
                               f"positive (m g x_arm = {A:.4f} N m): wrong pivot edge, or the object did not tip")
    return prepared


def smooth_within_states(q: np.ndarray, state: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    """Savitzky-Golay smoothing (order 3, window_s) within each pull or return run: the arc and
    the forces along it are smooth, so the filter removes noise without bending the signal."""
    out = q.copy()
    n = int(round(window_s / float(np.median(np.diff(t))))) | 1
    if n < 5:
        return out
    for st, a, b in segments(state):
        if st in (STATE_PULL, STATE_RETURN) and b - a > n:
            out[a:b] = median_savgol(q[a:b], median_window=1, sg_window=n, sg_order=3)
    return out


def moment_least_squares(p: PreparedTrial) -> tuple[float, float]:
    """Linear fit of tau = A cos(theta) - B sin(theta) (+ sign b) about the circle-fit pivot:
    A = m g x_arm, B = m g z_c [N m]; initial values, plausibility and the hysteresis prior's scale."""
    theta, _ = tilt(p.block, p.delta0)
    cols = [np.cos(theta), -np.sin(theta)] + ([p.block.sign.astype(float)] if p.has_return else [])
    fx, fz = p.block.force_xz[:, 0], p.block.force_xz[:, 1]
    tau_about_fit = p.block.tau_y - p.delta0[1] * fx + p.delta0[0] * fz
    sol, *_ = np.linalg.lstsq(np.column_stack(cols), tau_about_fit, rcond=None)
    return float(sol[0]), float(sol[1])
