"""Estimator settings: one small documented dataclass."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class EstimatorSettings:
    huber_k: float = 1.345  # Huber threshold in sigmas (95 % efficiency under Gaussian noise)
    block_samples: int = 1000  # samples per vectorised factor
    theta_on_min_rad: float = math.radians(0.15)  # lift-off: tilt must exceed this ...
    theta_on_noise_multiple: float = 8.0  # ... and this many SDs of the tilt at rest
    min_tilt_span_rad: float = math.radians(2.0)  # below this x_c and z_c are not separable
    min_lifted_samples: int = 100
    min_press_N: float = 0.2  # hold-phase press below this: no contact, or a dead sensor
    consistency_sd: float = 4.0  # warn when a trial or the vision pivot is this many SDs off
    min_return_samples: int = 100  # fewer lifted return samples: hysteresis cannot be cancelled
    quiet_force_N: float = 0.3  # |f| below this: out of contact (bias windows)
    quiet_min_s: float = 0.2
    quiet_margin_s: float = 0.05
    # Priors on the sensor bias rate, broad against the drift of a warmed-up F/T sensor; the
    # out-of-contact windows before and after the trial measure it.
    drift_prior_force_N_per_s: float = 2e-3
    drift_prior_torque_Nm_per_s: float = 1e-4
    # The file format promises a tare out of contact; a stale tare is bounded by this prior and
    # measured by the out-of-contact windows.
    tare_offset_prior_force_N: float = 0.05
    tare_offset_prior_torque_Nm: float = 2e-3
    # Hysteresis (fingertip/pivot friction) as a fraction of the balancing moment m g x_arm: the
    # return phase measures it; without one this prior bounds what it can do to the estimate.
    hysteresis_prior_frac: float = 0.05
    dwell_speed_frac: float = 0.2  # slower than this fraction of the arc's median speed: a dwell, not fitted
    tilt_smooth_s: float = 0.2  # Savitzky-Golay window on the fingertip path for the tilt [s]
    filter_fit: bool = False  # fit the median+Savitzky-Golay filtered wrench instead of raw
    median_window: int = 5
    sg_window: int = 51
    sg_order: int = 3
    max_iterations: int = 30
    # "random_effects": each trial alone, then pooled with a between-trial covariance and each
    # trial's model discrepancy (fgtip.graph.object_stage); "joint": one graph over all trials
    fusion: str = "random_effects"
    noise_passes: int = 1  # solve, refit noise scales from residuals, solve again
    # x_c given without an SD (never exact): a person locates a real object's CoM from CAD and a
    # scale, or by balancing it on an edge, to a few millimetres
    x_c_given_sd: float = 2e-3
    width_given_sd: float = 5e-4
    # The edge the object tips about is rounded (a real base): it rolls, the contact moving
    # rho theta (core.models.residuals.tip_torque). A range (lo, hi) [m]: fitted at its middle, its
    # spread a systematic uniform error (fgtip.graph.discrepancy). None: a sharp, fixed pivot. (A
    # pybullet mesh on its contact margin does not roll: edge_inset_range_m below.)
    edge_radius_range_m: tuple[float, float] | None = None
    # The part of that rounding vision does not see [m]: 0 on a real cell. The contact sits under
    # the rounding's centre, inset from the side face seen by (edge radius - this): x_c and the
    # width are the faces', the arms the contacts'.
    contact_margin_m: float = 0.0
    # The edge the object tips about is set in from the side face vision sees, without rolling: a
    # fillet or chamfer the body stands on the flat of (a pybullet mesh on its contact margin
    # pivots at its bottom face's edge, in by the fillet: docs/decisions/inset-edge.md), a foot
    # ring. A range (lo, hi) [m]: fitted at its middle, its spread a systematic uniform error.
    # None: the edge is the side face's.
    edge_inset_range_m: tuple[float, float] | None = None
