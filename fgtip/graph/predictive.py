"""The posterior predictive check of one trial: does the fitted model reproduce what was recorded?

For a trial's lifted samples the recorded curve is the applied moment about the true pivot with
the sensor bias and the pivot offset removed (the trial's nuisances at their posterior means),
against the tilt. The prediction at each recorded tilt is the quasi-static moment
m g (x_arm cos theta - z_c sin theta) + sign b for S draws of the object's variables from a
Gaussian posterior, plus the trial's fitted sample noise sigma_tau; its 95 % band is the draws'
mean +- 1.96 of (the draws' SD and sigma_tau combined). Mode 1's slip force is predicted the same
way, mu_t (m g + f_down) with the push's own SD.

Which posterior predicts a trial (the caller decides; fgtip.estimator): the object's posterior
without that trial (leave one out) when another trial over the same edge remains, else the
posterior of all trials. An in-sample check can only see the model's shape failing (the curve is
not m g (x cos - z sin) + noise); a trial that is internally consistent but disagrees with the
others - an offset in one trial's F/T while it was in contact reads as another m x_c - is seen
only leave-one-out. Mode 1 is a single measurement and the only one of mu_t, so slip_z is ~0 by
construction unless mu_t has other information; it is reported for the record.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.models.moment import gravity_moment
from core.models.residuals import TipBlock, tilt, tip_torque
from fgtip.graph.interval import Z95
from fgtip.graph.posterior import Posterior


@dataclass(frozen=True)
class PredictiveParams:
    draws: int = 400  # S posterior draws per trial
    seed: int = 0  # of the draws: a report is reproducible
    inside_bar: float = 0.9  # a trial passes with at least this fraction of its curve inside the band
    plot_points: int = 400  # recorded samples kept for the report's plot


@dataclass(frozen=True)
class TrialPredictive:
    index: int
    basis: str  # "leave_one_out" (the others' posterior) | "in_sample" (all trials')
    inside_95: float  # fraction of the recorded moment curve inside the 95 % predictive band
    max_z: float  # largest |recorded - predicted mean| / predictive SD over the curve
    median_abs_z: float  # its median: ~0.67 for a model that explains the curve
    slip_z: float | None  # Mode 1: (f_t - predicted) / predictive SD; None without a push
    passed: bool
    theta: np.ndarray  # shape=(k,) the plot's samples: tilt [rad] ...
    recorded: np.ndarray  # ... the recorded moment [N m] ...
    band: np.ndarray  # shape=(k, 3) ... and the prediction's lower 95 %, mean, upper 95 % [N m]

    def as_dict(self) -> dict:
        return {"basis": self.basis, "inside_95": self.inside_95, "max_z": self.max_z,
                "median_abs_z": self.median_abs_z, "slip_z": self.slip_z, "passed": self.passed}


def draw(post: Posterior, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """n joint draws of the posterior's variables, by name, each shape=(n,)."""
    x = rng.multivariate_normal(post.mean, post.cov, size=n, method="eigh")
    return {name: x[:, i] for i, name in enumerate(post.names)}


def recorded_moment(block: TipBlock, nuisance: dict, rho: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(tilt about the true pivot [rad], the applied moment about the contact with the bias
    removed [N m]) of the block's samples, the trial's nuisances (b, delta, drift, offset) at
    their means; rho [m]: the rounding of the edge it rolls on."""
    get = lambda k: np.asarray(nuisance[k]["mean"], float)  # noqa: E731
    b = float(get("b")[0])
    theta, _ = tilt(block, get("delta"), rho)
    r, _ = tip_torque(block, 0.0, 0.0, 0.0, 0.0, b, get("delta"), get("drift"), get("offset"), rho=rho)
    return theta, r + block.sign * b  # with m = 0 the residual is the measurement less sign b


def check_trial(index: int, block: TipBlock, nuisance: dict, sigma_tau: float, post: Posterior, basis: str,
                slip=None, params: PredictiveParams = PredictiveParams(),
                edge: tuple[float, float] = (0.0, 0.0)) -> TrialPredictive:
    """The check of one trial's lifted samples (block) against post (see the module's docstring).
    slip: the session's SlipMeasurement or None; edge: (rho, arm_shift) [m], the rolling edge
    (fgtip.graph.problem.edge_geometry)."""
    rho, arm_shift = edge
    rng = np.random.default_rng(params.seed + index)
    d = draw(post, params.draws, rng)
    theta, recorded = recorded_moment(block, nuisance, rho)
    b = float(np.asarray(nuisance["b"]["mean"], float)[0])
    width = d.get("width", np.zeros(params.draws))
    x_arm = (width - d["x_c"] if block.far_edge else d["x_c"]) + arm_shift
    model = gravity_moment(theta[None, :], d["m"][:, None], x_arm[:, None], d["z_c"][:, None] - rho, block.gravity)
    model = model + block.sign[None, :] * b  # shape=(S, n)
    mean = model.mean(axis=0)
    sd = np.sqrt(model.var(axis=0) + sigma_tau ** 2)
    z = np.abs(recorded - mean) / sd
    inside = float(np.mean(z <= Z95))
    slip_z = None
    if slip is not None and "mu_t" in d:
        pred = d["mu_t"] * (d["m"] * block.gravity + slip.f_down)
        slip_z = float((slip.f_t - pred.mean()) / np.sqrt(pred.var() + slip.f_t_sd ** 2))
    keep = np.linspace(0, len(theta) - 1, min(len(theta), params.plot_points)).astype(int)
    band = np.column_stack([mean - Z95 * sd, mean, mean + Z95 * sd])[keep]
    return TrialPredictive(index, basis, inside, float(z.max()), float(np.median(z)), slip_z,
                           inside >= params.inside_bar, theta[keep], recorded[keep], band)


def failure_warning(c: TrialPredictive, bar: float) -> str:
    how = "predicted from the other trials" if c.basis == "leave_one_out" else "predicted from all trials"
    return (f"trial {c.index:02d}: fails the posterior predictive check: {100 * c.inside_95:.0f} % of the recorded "
            f"moment-tilt curve inside the 95 % band (bar {100 * bar:.0f} %), largest deviation {c.max_z:.1f} SD "
            f"({how}): the model does not explain this trial - inspect it (a sensor offset, finger or table slip)")
