"""Streaming estimation: feed F/T and pose rows as they arrive, read the posterior at any time.

A growing batch over the same factors as the offline estimator. The hold phase fixes the rest
pose and the first noise level; from then on each new lifted sample joins the newest factor
block, and every update makes one Gauss-Newton step warm-started from the previous estimate,
whose linearisation also gives the covariance. Every block_samples samples the noise scales are
refitted to all residuals (as offline) and the older blocks are relinearised into linear
factors, so an update costs about one block. Until the trial ends there is no bias window after
it, and the vision axis and a causal mean of the force are used; finish() runs the full offline
pipeline on everything received.
"""
from __future__ import annotations

import dataclasses

import gtsam
import numpy as np

from core.models.frames import base_pose_sensor, pivot_R_base_from_axis, rotation_matrices, wrench_on_object
from core.models.pad_compliance import deflected_tip
from core.models.phases import rest_mask
from core.models.residuals import TipBlock, tilt
from core.models.tool_gravity import untare_orientation_change
from core.trial.records import (
    STATE_HOLD,
    STATE_PULL,
    STATE_RETURN,
    FtStream,
    ObjectMeta,
    PoseStream,
    Push,
    Trial,
    TrialSet,
)
from fgtip.estimator import Result, estimate
from fgtip.graph.covariance import information, scaled_inverse
from fgtip.graph.factors import read
from fgtip.graph.posterior import Posterior
from fgtip.graph.problem import ObjectProblem, Priors
from fgtip.preprocess.push import SlipMeasurement
from fgtip.preprocess.tip import SIGMA_TAU_FLOOR, PivotFrame, PreparedTrial, bias_windows
from fgtip.settings import EstimatorSettings

FORCE_AVERAGE_SAMPLES = 100  # causal mean of the force in the delta x f term (see preprocess.tip)
ARC_SIGMA_M = 5e-5  # fingertip arc scatter assumed while streaming (refitted by finish())


class StreamingEstimator:
    def __init__(self, meta: ObjectMeta, priors: Priors, slip: SlipMeasurement | None = None,
                 settings: EstimatorSettings = EstimatorSettings(), trial_index: int = 1,
                 push: Push | None = None):
        self.meta, self.priors, self.slip, self.settings = meta, priors, slip, settings
        self.index = trial_index
        self.push = push
        self._ft_all = np.zeros((0, 7))
        self._pose_all = np.zeros((0, 9))
        self._done = 0  # F/T rows already turned into samples
        self._rest = None  # (q_rest, sigma_tau, theta_on) once the hold phase is over
        self._cols = {k: [] for k in ("tau_y", "fx", "fz", "tip_q", "sensor_q", "dt", "sign")}
        self._n_lifted = 0
        self._problem: ObjectProblem | None = None
        self._frozen_n = 0
        self._windows = ()
        self._frozen_scales: tuple[float, float] | None = None
        self._posterior: Posterior | None = None
        self._pivot_R_base = pivot_R_base_from_axis(meta.pivot.axis)
        self._tip_R_sensor = rotation_matrices(meta.tip_q_sensor)[0]
        self._base_R_sensor_tare = None  # shape=(1, 3, 3) once the first pose row is in

    # ---- input ---------------------------------------------------------------------------
    def feed(self, ft_rows: np.ndarray | None = None, pose_rows: np.ndarray | None = None) -> Posterior | None:
        """Rows in the trial-file column order (t_s,fx..tz / t_s,x..qw,state). Returns the current
        posterior, or None before the object has lifted enough to identify anything."""
        if ft_rows is not None and len(ft_rows):
            self._ft_all = np.vstack([self._ft_all, np.asarray(ft_rows, float)])
        if pose_rows is not None and len(pose_rows):
            self._pose_all = np.vstack([self._pose_all, np.asarray(pose_rows, float)])
        if len(self._pose_all) < 2 or len(self._ft_all) == 0:
            return self._posterior
        if self._rest is None and not self._init_rest():
            return self._posterior
        added = self._ingest()
        if added and self._n_lifted >= self.settings.min_lifted_samples:
            self._update()
        return self._posterior

    def posterior(self) -> Posterior | None:
        return self._posterior

    # ---- internals -----------------------------------------------------------------------
    def _frame(self, rows: np.ndarray):
        """Pivot-frame quantities of F/T rows (pose interpolated)."""
        P = self._pose_all
        t = rows[:, 0]
        pos = np.column_stack([np.interp(t, P[:, 0], P[:, 1 + j]) for j in range(3)])
        k = np.clip(np.searchsorted(P[:, 0], t, side="right") - 1, 0, len(P) - 1)
        base_R_tip = rotation_matrices(P[k, 4:8])
        base_R_sensor, base_p_sensor = base_pose_sensor(pos, base_R_tip, self.meta.tip_t_sensor, self._tip_R_sensor)
        if self._base_R_sensor_tare is None:  # the tare was taken at the stream's first pose
            self._base_R_sensor_tare = base_pose_sensor(
                P[:1, 1:4], rotation_matrices(P[:1, 4:8]), self.meta.tip_t_sensor, self._tip_R_sensor)[0]
        m = self.meta
        wrench = untare_orientation_change(np.vstack([np.zeros(6), rows[:, 1:7]]),
                                           np.concatenate([self._base_R_sensor_tare, base_R_sensor]),
                                           m.tool_mass, m.tool_com, m.gravity)[1:]
        ball = deflected_tip(pos, base_R_sensor, wrench[:, :3], m.pad_compliance)  # as pivot_frame does
        pivot_R_sensor = self._pivot_R_base @ base_R_sensor
        pivot_p_sensor = (base_p_sensor - m.pivot.point) @ self._pivot_R_base.T
        f_O, tau_O = wrench_on_object(wrench, pivot_R_sensor, pivot_p_sensor)
        tip = (ball - m.pivot.point) @ self._pivot_R_base.T
        return PivotFrame(t=t, state=P[k, 8].astype(int), tau_y=tau_O[:, 1], force_xz=f_O[:, [0, 2]],
                          tip_q=tip[:, [0, 2]], sensor_q=pivot_p_sensor[:, [0, 2]],
                          reading_O=np.column_stack([-f_O[:, 0], -f_O[:, 2],
                                                     np.einsum("nj,nj->n", pivot_R_sensor[:, 1], wrench[:, 3:])]),
                          force_norm=np.linalg.norm(rows[:, 1:4], axis=1))

    def _init_rest(self) -> bool:
        P = self._pose_all
        st = P[:, 8].astype(int)
        if not ((st == STATE_HOLD).any() and (st[-1] in (STATE_PULL, STATE_RETURN))):
            return False
        upto = self._ft_all[self._ft_all[:, 0] <= P[-1, 0]]
        fr = self._frame(upto)
        hold = rest_mask(fr.state)
        if hold.sum() < 10:
            return False
        q_rest = fr.tip_q[hold].mean(axis=0)
        sigma_tau = max(float(np.std(fr.tau_y[hold])), SIGMA_TAU_FLOOR)
        theta_hold = np.arctan2(fr.tip_q[hold, 0], fr.tip_q[hold, 1]) - np.arctan2(q_rest[0], q_rest[1])
        self._windows = tuple(bias_windows(fr, self.settings))  # the tare check before contact
        theta_on = max(self.settings.theta_on_min_rad, self.settings.theta_on_noise_multiple * float(np.std(theta_hold)))
        self._rest = (q_rest, sigma_tau, theta_on, float(self._ft_all[0, 0]))
        self._done = int(np.searchsorted(self._ft_all[:, 0], P[:, 0][st == STATE_HOLD][-1], side="right"))
        return True

    def _ingest(self) -> int:
        P = self._pose_all
        end = int(np.searchsorted(self._ft_all[:, 0], P[-1, 0], side="right"))
        if end <= self._done:
            return 0
        lo = max(0, self._done - FORCE_AVERAGE_SAMPLES + 1)
        fr = self._frame(self._ft_all[lo:end])
        t, state, tau, f, tip, p = fr.t, fr.state, fr.tau_y, fr.force_xz, fr.tip_q, fr.sensor_q
        c = np.cumsum(np.vstack([np.zeros((1, 2)), f]), axis=0)
        win = np.minimum(np.arange(1, len(f) + 1), FORCE_AVERAGE_SAMPLES)
        f_avg = (c[1:] - c[np.arange(1, len(f) + 1) - win]) / win[:, None]
        off = self._done - lo
        t, state, tau, f_avg, tip, p = t[off:], state[off:], tau[off:], f_avg[off:], tip[off:], p[off:]
        self._done = end
        q_rest, _, theta_on, t0 = self._rest
        delta = self._delta()
        blk = TipBlock(tau, f_avg, tip, q_rest, p, t - t0, np.where(state == STATE_RETURN, -1, 1),
                       self.meta.edge == "far", self.meta.gravity)
        theta, _ = tilt(blk, delta)
        keep = np.isin(state, (STATE_PULL, STATE_RETURN)) & (theta > theta_on)
        for k, v in (("tau_y", tau), ("fx", f_avg[:, 0]), ("fz", f_avg[:, 1]), ("tip_q", tip), ("sensor_q", p),
                     ("dt", t - t0), ("sign", blk.sign)):
            self._cols[k].append(v[keep])
        n = int(keep.sum())
        self._n_lifted += n
        return n

    def _delta(self) -> np.ndarray:
        if self._problem is not None and self._problem.values is not None:
            return read(self._problem.values, self._problem.trial_vars(self._problem.trials[0])["delta"])
        return np.zeros(2)

    def _prepared(self, start: int) -> PreparedTrial:
        """The lifted samples from `start` on (earlier ones are frozen linear factors)."""
        cat = {k: np.concatenate(v)[start:] for k, v in self._cols.items()}
        self._cols = {k: [np.concatenate(v)] for k, v in self._cols.items()}  # keep one array per column
        q_rest, sigma_tau, theta_on, _ = self._rest
        block = TipBlock(cat["tau_y"], np.column_stack([cat["fx"], cat["fz"]]), cat["tip_q"], q_rest,
                         cat["sensor_q"], cat["dt"], cat["sign"], self.meta.edge == "far", self.meta.gravity)
        arc = np.vstack([q_rest[None], block.tip_q]) if start == 0 else block.tip_q
        idx = np.arange(len(block))
        segments = tuple(seg for seg in (idx[block.sign > 0], idx[block.sign < 0]) if len(seg))
        return PreparedTrial(
            index=self.index, block=block, arc_points=arc, bias_windows=self._windows, segments=segments,
            far_edge=self.meta.edge == "far", has_return=self._has_return(), pivot_sd=self.meta.pivot.sd_m,
            pivot_sd_z=self.meta.pivot.sd_z_m,
            delta0=self._delta(), radius0=float(np.linalg.norm(q_rest - self._delta())), sigma_tau0=sigma_tau,
            sigma_arc0=ARC_SIGMA_M, theta_on=theta_on, max_tilt=0.0, press_N=0.0, duration_s=0.0, frame=None,
            frame_axis=self.meta.pivot.axis, vision_point=self.meta.pivot.point)

    def _has_return(self) -> bool:
        return int((np.concatenate(self._cols["sign"]) < 0).sum()) >= self.settings.min_return_samples

    def _update(self) -> None:
        prob = self._problem
        if prob is None:
            p = self._prepared(0)
            prob = ObjectProblem(self.settings, self.meta.gravity, self.priors, self.slip)
            prob.add_trial(p)
            prob.sigma_arc[p.index] = ARC_SIGMA_M
            prob.values = prob.initial_values()
            self._problem, self._frozen_n = prob, 0
        else:
            prob.trials[0] = self._prepared(self._frozen_n)
        p = prob.trials[0]
        if len(p.block) >= 2 * self.settings.block_samples:
            self._freeze(prob, p)
            p = prob.trials[0]
        G = prob.graph()
        lin = G.linearize(prob.values)
        step = lin.optimize(gtsam.EliminateQR)
        cov_all = scaled_inverse(information(lin, prob.all_vars()))
        prob.values = prob.values.retract(step)
        ov = prob.object_vars()
        k = len(ov)
        self._posterior = Posterior(names=tuple(v.name for v in ov),
                                    mean=np.array([read(prob.values, v) for v in ov]), cov=cov_all[:k, :k],
                                    identified=prob.identified, x_c_source=prob.x_c_source, iterations=1)

    def _freeze(self, prob: ObjectProblem, p: PreparedTrial) -> None:
        """Refit the noise scales to all residuals so far (robust, with the autocorrelation
        factor, as offline), then linearise all but the newest block at the current estimate as
        LinearContainerFactors: updates in between cost one block, not the whole history. Blocks
        frozen earlier are relinearised only when a noise scale moved by more than 5 %."""
        bs = self.settings.block_samples
        n_frozen = self._frozen_n + (len(p.block) // bs - 1) * bs
        full = self._prepared(0)
        prob.trials[0] = full
        prob.refit_noise(prob.values)
        scales = (prob.sigma_tau[self.index], prob.sigma_arc[self.index])
        stale = self._frozen_scales is None or any(abs(a / b - 1) > 0.05 for a, b in zip(scales, self._frozen_scales))
        start = 0 if stale else self._frozen_n
        head = dataclasses.replace(full, block=full.block.take(slice(start, n_frozen)),
                                   arc_points=full.arc_points[start + (1 if start else 0): n_frozen + 1])
        if stale:
            prob.sigma_tau[self.index], prob.sigma_arc[self.index] = scales
            prob.extra_factors = []
            self._frozen_scales = scales
        else:  # keep the scales the frozen blocks were whitened with
            prob.sigma_tau[self.index], prob.sigma_arc[self.index] = self._frozen_scales
        G = gtsam.NonlinearFactorGraph()
        prob.add_sample_factors(G, head, {v.name: v for v in prob.object_vars()})
        lin = G.linearize(prob.values)
        prob.extra_factors += [gtsam.LinearContainerFactor(lin.at(i), prob.values) for i in range(lin.size())]
        self._frozen_n = n_frozen
        prob.trials[0] = self._prepared(self._frozen_n)

    def received(self) -> Trial:
        """Every row fed so far, as the trial it records."""
        ft = FtStream(t=self._ft_all[:, 0].copy(), wrench=self._ft_all[:, 1:7].copy())
        P = self._pose_all
        pose = PoseStream(t=P[:, 0].copy(), base_t_tip=P[:, 1:4].copy(), base_q_tip=P[:, 4:8].copy(),
                          state=P[:, 8].astype(int))
        return Trial(index=self.index, ft=ft, pose=pose, meta=self.meta, source="<stream>")

    def finish(self) -> Result:
        """The offline estimate of everything received (full pipeline: axis from the arc,
        smoothed regressors, bias windows, noise scales refitted)."""
        ts = TrialSet(path="<stream>", meta=self.meta, trials=(self.received(),), push=self.push)
        x_c = (self.priors.x_c.mean, self.priors.x_c.sd) if self.priors.x_c else None
        width = (self.priors.width.mean, self.priors.width.sd) if self.priors.width else None
        return estimate(ts, self.settings, x_c=x_c, width=width)
