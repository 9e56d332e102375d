"""One object's factor graph: build, solve (with noise scales refitted to residuals), marginals.

Variables: m, z_c, x_c (with its prior), mu_t (when a push was recorded), the footprint width
(when trials tip over the far edge), and per trial the pivot offset delta, the arc radius, the
hysteresis torque b and the sensor bias (offset at the tare and rate, in {O}). Factors: moment
balance and fingertip arc over blocks of samples, Mode 1 slip, vision pivot, out-of-contact bias
windows, priors. When m is not identified, x_c (and with far-edge trials only, the width) is
pinned as a gauge so that the identified combinations can still be read off.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import gtsam
import numpy as np

from core.models import residuals as res
from core.trial.records import Gaussian1
from fgtip.graph.covariance import joint_covariance
from fgtip.graph.factors import block_factor, prior_factor, read
from fgtip.graph.gauss_newton import CONVERGED_DECREASE, gauss_newton
from fgtip.graph.keys import Var, object_var, trial_var
from fgtip.graph.posterior import Posterior
from fgtip.preprocess.noise_scale import robust_sigma, segment_kappa
from fgtip.preprocess.push import SlipMeasurement
from fgtip.preprocess.tip import SIGMA_ARC_FLOOR, SIGMA_TAU_FLOOR, PreparedTrial, moment_least_squares
from fgtip.settings import EstimatorSettings

GAUGE_X_C = 1.0  # [m] x_c pinned here when m is not identified; m then reads as m*x_c
GAUGE_SD = 1e-7


@dataclass(frozen=True)
class Priors:
    x_c: Gaussian1 | None
    width: Gaussian1 | None
    x_c_given: bool = False  # x_c came without an SD (the paper's "given"); it still gets one


class ObjectProblem:
    def __init__(self, settings: EstimatorSettings, gravity: float, priors: Priors,
                 slip: SlipMeasurement | None):
        self.settings = settings
        self.gravity = gravity
        self.priors = priors
        self.slip = slip
        self.trials: list[PreparedTrial] = []
        self.sigma_tau: dict[int, float] = {}
        self.sigma_arc: dict[int, float] = {}
        self.values: gtsam.Values | None = None
        self.huber = True  # off for the Cramer-Rao bound (Gaussian likelihood)
        self.extra_factors: list = []  # e.g. linearised (frozen) sample blocks while streaming
        self.moment_fit: dict[int, tuple[float, float]] = {}  # (m g x_arm, m g z_c) by linear LS
        self.arm_shift = edge_geometry(settings)[1]  # x_c and the width are the faces'; 0: the contacts' own (stage 1)

    # ---- structure -----------------------------------------------------------------------
    def add_trial(self, p: PreparedTrial) -> None:
        self.trials.append(p)
        self.sigma_tau[p.index] = p.sigma_tau0
        self.sigma_arc[p.index] = p.sigma_arc0
        self.moment_fit[p.index] = moment_least_squares(p)
        self.values = None

    @property
    def has_near(self) -> bool:
        return any(not p.far_edge for p in self.trials)

    @property
    def has_far(self) -> bool:
        return any(p.far_edge for p in self.trials)

    @property
    def two_pivots(self) -> bool:
        return self.has_near and self.has_far and self.priors.width is not None

    @property
    def identified(self) -> bool:
        if self.two_pivots:
            return True
        if self.priors.x_c is None:
            return False
        return self.has_near or self.priors.width is not None

    @property
    def near_defined(self) -> bool:
        """theta* and m*x_c refer to the near edge: they need a near trial or an identified x_c."""
        return self.identified or self.has_near

    @property
    def x_c_source(self) -> str | None:
        if self.two_pivots:
            return "two_pivots"
        if self.identified:
            return "given" if self.priors.x_c_given else "prior"
        return None

    def object_vars(self) -> list[Var]:
        names = ["m", "x_c", "z_c"]
        if self.slip is not None:
            names.append("mu_t")
        if self.has_far:
            names.append("width")
        return [object_var(n) for n in names]

    @property
    def rho(self) -> float:
        return edge_geometry(self.settings)[0]

    def trial_vars(self, p: PreparedTrial) -> dict[str, Var]:
        return {n: trial_var(n, p.index) for n in ("delta", "drift", "offset", "radius", "b")}

    # ---- initial values ------------------------------------------------------------------
    def initial_values(self) -> gtsam.Values:
        """From the per-trial linear fits of (m g x_arm, m g z_c), the x_c prior (or the two
        edges, or the gauge) splits m from x_c."""
        g = self.gravity
        near = [self.moment_fit[p.index][0] for p in self.trials if not p.far_edge]
        far = [self.moment_fit[p.index][0] for p in self.trials if p.far_edge]
        A = float(np.mean(near)) if near else None
        Af = float(np.mean(far)) if far else None
        x_c, w = self._gauge_x_c_width()
        if self.two_pivots:
            mg = (A + Af) / self.priors.width.mean
            x_c = A / mg
        elif self.identified:
            x_c = self.priors.x_c.mean
            mg = A / x_c if A is not None else Af / (self.priors.width.mean - x_c)
        else:
            mg = A / x_c if A is not None else Af / (w - x_c)
        mg = max(mg, 1e-6)
        m = mg / g
        bz = np.mean([self.moment_fit[p.index][1] for p in self.trials])
        v = gtsam.Values()
        v.insert(object_var("m").key, float(m))
        v.insert(object_var("x_c").key, float(x_c))
        v.insert(object_var("z_c").key, float(max(bz / mg, 1e-3)))
        if self.slip is not None:
            v.insert(object_var("mu_t").key, float(self.slip.f_t / (m * g + self.slip.f_down)))
        if self.has_far:
            if w is None:
                w = self.priors.width.mean if self.priors.width is not None else (Af / mg + x_c)
            v.insert(object_var("width").key, float(w))
        for p in self.trials:
            tv = self.trial_vars(p)
            v.insert(tv["delta"].key, np.asarray(p.delta0, float))
            v.insert(tv["radius"].key, float(p.radius0))
            v.insert(tv["b"].key, 0.0)
            start = [w_ for w_ in p.bias_windows if w_.dt_tare < 1.0]
            late = [w_ for w_ in p.bias_windows if w_.dt_tare > 1.0]
            offset = start[0].mean if start else np.zeros(3)
            v.insert(tv["offset"].key, np.asarray(offset, float))
            v.insert(tv["drift"].key, (late[-1].mean - offset) / late[-1].dt_tare if late else np.zeros(3))
        return v

    def _gauge_x_c_width(self) -> tuple[float | None, float | None]:
        """Pinned (x_c, width) when m is not identified: x_c = 1 m makes m read as m*x_c; with
        far-edge trials only, the width is pinned too so that the far arm W - x_c is 1 m."""
        if self.identified:
            return None, None
        if self.has_near:
            return GAUGE_X_C, None
        return GAUGE_X_C, 2 * GAUGE_X_C

    # ---- the graph -----------------------------------------------------------------------
    def graph(self) -> gtsam.NonlinearFactorGraph:
        G = gtsam.NonlinearFactorGraph()
        ov = {v.name: v for v in self.object_vars()}
        self.add_object_factors(G, ov)
        for p in self.trials:
            self._add_trial_factors(G, p, ov)
        for f in self.extra_factors:
            G.add(f)
        return G

    def add_object_factors(self, G, ov: dict[str, Var]) -> None:
        """The x_c and width priors (or the gauge) and the Mode 1 slip factor."""
        gauge_x, gauge_w = self._gauge_x_c_width()
        if gauge_x is not None:
            G.add(prior_factor(ov["x_c"], gauge_x, GAUGE_SD))
        elif self.priors.x_c is not None:
            G.add(prior_factor(ov["x_c"], self.priors.x_c.mean, self.priors.x_c.sd))
        if "width" in ov:
            if gauge_w is not None:
                G.add(prior_factor(ov["width"], gauge_w, GAUGE_SD))
            elif self.priors.width is not None and self.identified:
                G.add(prior_factor(ov["width"], self.priors.width.mean, self.priors.width.sd))
        if self.slip is not None:
            sm, g = self.slip, self.gravity
            G.add(block_factor([ov["mu_t"], ov["m"]],
                               lambda v, sm=sm: res.slip(sm.f_t, sm.f_down, g, v["mu_t"], v["m"]),
                               sm.f_t_sd, 1))

    def _add_trial_factors(self, G, p: PreparedTrial, ov: dict[str, Var]) -> None:
        self.add_sample_factors(G, p, ov)
        self.add_trial_priors(G, p)

    def add_sample_factors(self, G, p: PreparedTrial, ov: dict[str, Var]) -> None:
        """Moment balance over p.block and arc over p.arc_points, in blocks of block_samples."""
        s = self.settings
        tv = self.trial_vars(p)
        torque_vars = [ov["m"], ov["x_c"], ov["z_c"]] + ([ov["width"]] if p.far_edge else []) + \
                      [tv["b"], tv["delta"], tv["drift"], tv["offset"]]
        names = [v.name for v in torque_vars]
        huber = s.huber_k if self.huber else None
        n = len(p.block)
        for a in range(0, n, s.block_samples):
            blk = p.block.take(slice(a, min(n, a + s.block_samples)))

            def fn(v, blk=blk):
                r, J = self.torque(blk, v)
                return r, {k: J[k] for k in names}
            G.add(block_factor(torque_vars, fn, _part(self.sigma_tau[p.index], a, len(blk)), len(blk), huber))
        pts = p.arc_points
        for a in range(0, len(pts), s.block_samples):
            chunk = pts[a:a + s.block_samples]

            def fn_arc(v, c=chunk):
                r, J = self.arc(p, c, v)
                return r, {k: J[k] for k in ("delta", "radius")}
            G.add(block_factor([tv["delta"], tv["radius"]], fn_arc,
                               _part(self.sigma_arc[p.index], a, len(chunk)), len(chunk), huber))

    def torque(self, blk, v: dict):
        """The moment residual at the point v (object and trial variables by name)."""
        return res.tip_torque(blk, v["m"], v["x_c"], v["z_c"], v.get("width", 0.0), v["b"], v["delta"],
                              v["drift"], v["offset"], rho=self.rho, arm_shift=self.arm_shift)

    def arc(self, p: PreparedTrial, points: np.ndarray, v: dict):
        return res.arc(points, v["delta"], v["radius"], self.rho, p.block.tip_q_rest)

    def add_trial_priors(self, G, p: PreparedTrial) -> None:
        """Vision pivot, bias priors and out-of-contact windows, hysteresis prior."""
        s = self.settings
        tv = self.trial_vars(p)
        G.add(prior_factor(tv["delta"], np.zeros(2), [p.pivot_sd, p.pivot_sd if p.pivot_sd_z is None else p.pivot_sd_z]))
        G.add(prior_factor(tv["drift"], np.zeros(3), [s.drift_prior_force_N_per_s,
                                                      s.drift_prior_force_N_per_s,
                                                      s.drift_prior_torque_Nm_per_s]))
        G.add(prior_factor(tv["offset"], np.zeros(3), [s.tare_offset_prior_force_N,
                                                       s.tare_offset_prior_force_N,
                                                       s.tare_offset_prior_torque_Nm]))
        for w in p.bias_windows:
            G.add(block_factor([tv["drift"], tv["offset"]],
                               lambda v, w=w: res.drift_window(w.dt_tare, w.mean, v["drift"], v["offset"]),
                               w.sd_of_mean, 3))
        G.add(prior_factor(tv["b"], 0.0, self.hysteresis_sd(p)))

    def hysteresis_sd(self, p: PreparedTrial) -> float:
        """Prior SD of b [N m]: a fraction of the trial's balancing moment at rest."""
        return max(self.settings.hysteresis_prior_frac * abs(self.moment_fit[p.index][0]), 1e-4)

    # ---- solving -------------------------------------------------------------------------
    def point(self, values: gtsam.Values, p: PreparedTrial) -> dict:
        ov = {v.name: read(values, v) for v in self.object_vars()}
        tv = {n: read(values, v) for n, v in self.trial_vars(p).items()}
        return {**ov, **tv}

    def refit_noise(self, values: gtsam.Values) -> None:
        for p in self.trials:
            x = self.point(values, p)
            r, _ = self.torque(p.block, x)
            kappa = segment_kappa(r, list(p.segments))
            self.sigma_tau[p.index] = max(robust_sigma(r) * math.sqrt(kappa), SIGMA_TAU_FLOOR)
            ra, _ = self.arc(p, p.arc_points, x)
            n_hold = len(p.arc_points) - len(p.block)
            kappa_a = segment_kappa(ra[n_hold:], list(p.segments))
            self.sigma_arc[p.index] = max(robust_sigma(ra) * math.sqrt(kappa_a), SIGMA_ARC_FLOOR)

    def solve(self, passes: int | None = None, max_iterations: int | None = None) -> Posterior:
        s = self.settings
        passes = s.noise_passes if passes is None else passes
        values = self.values if self.values is not None else self.initial_values()
        it_total, converged = 0, True
        for k in range(passes + 1):
            G = self.graph()
            # Before a noise refit a rough optimum will do (0.14 SD); the last pass converges.
            out = gauss_newton(G, values, max_iterations or s.max_iterations,
                               tolerance=1e-2 if k < passes else CONVERGED_DECREASE)
            values, it_total, converged = out.values, it_total + out.iterations, out.converged
            if k < passes:
                self.refit_noise(values)
        self.values = values
        return self.posterior(out.linearized, values, it_total, converged)

    def all_vars(self) -> list[Var]:
        out = self.object_vars()
        for p in self.trials:
            out += list(self.trial_vars(p).values())
        return out

    def posterior(self, lin: gtsam.GaussianFactorGraph, values: gtsam.Values, iterations: int,
                  converged: bool) -> Posterior:
        """Mean from values, covariance from the linearised graph lin."""
        ov = self.object_vars()
        allv = self.all_vars()
        full = joint_covariance(lin, allv)["__all__"]
        k = len(ov)  # object variables come first in all_vars
        cov = full[:k, :k]
        mean = np.array([read(values, v) for v in ov])
        nuisance, i = {}, k
        for p in self.trials:
            d = {}
            for n, v in self.trial_vars(p).items():
                val = np.atleast_1d(read(values, v)).astype(float)
                d[n] = {"mean": val.tolist(), "sd": np.sqrt(np.diag(full[i:i + v.dim, i:i + v.dim])).tolist()}
                i += v.dim
            d["pivot_sd"] = p.pivot_sd
            nuisance[p.index] = d
        noise = {p.index: {"sigma_tau_Nm": self.sigma_tau[p.index], "sigma_arc_m": self.sigma_arc[p.index]}
                 for p in self.trials}
        return Posterior(names=tuple(v.name for v in ov), mean=mean, cov=cov,
                         identified=self.identified, x_c_source=self.x_c_source,
                         nuisance=nuisance, noise=noise, iterations=iterations, converged=converged,
                         near_defined=self.near_defined)


def edge_geometry(settings: EstimatorSettings) -> tuple[float, float]:
    """(rho, arm_shift) [m]: the rounding radius of the edge the object rolls on, fitted at the
    middle of its range (0: a sharp, fixed pivot), and minus the contact's inset under the side
    face vision sees (the rounding less what vision does not see, the cell's contact margin; plus
    a fixed edge's inset, at the middle of its range)."""
    r, i = settings.edge_radius_range_m, settings.edge_inset_range_m
    rho = 0.0 if r is None else 0.5 * (r[0] + r[1])
    inset = 0.0 if i is None else 0.5 * (i[0] + i[1])
    return rho, -max(rho - settings.contact_margin_m, 0.0) - inset


def _part(sigma, start: int, n: int):
    """A scalar sigma, or the slice of a per-sample sigma array."""
    return sigma if np.isscalar(sigma) else sigma[start:start + n]

