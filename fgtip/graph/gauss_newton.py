"""Gauss-Newton over graph.linearize with step halving.

gtsam's Python optimizers copy the whole Values on every CustomFactor callback; this loop calls
linearize once per iteration instead (docs/design.md, "Estimation"). It stops on the decrease that
the linear model predicts (in chi^2 units: 1 is one sigma of the posterior), so a converged step
costs no extra pass over the factors, and it hands back that last linearisation for the
covariance."""
from __future__ import annotations

from dataclasses import dataclass

import gtsam

# A predicted chi^2 decrease d moves the estimate by at most ~sqrt(2 d) posterior SDs:
# 1e-4 is 0.014 SD.
CONVERGED_DECREASE = 1e-4
# Above this the step is checked on the nonlinear cost (and halved if it does not descend).
TRUST_DECREASE = 1.0


@dataclass(frozen=True)
class GNResult:
    values: gtsam.Values
    linearized: gtsam.GaussianFactorGraph  # at (or within a converged step of) values
    iterations: int
    converged: bool


def gauss_newton(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
                 max_iterations: int = 30, tolerance: float = CONVERGED_DECREASE) -> GNResult:
    """tolerance: stop when the predicted chi^2 decrease is below it."""
    err = None
    for it in range(1, max_iterations + 1):
        lin = graph.linearize(values)
        step = lin.optimize(gtsam.EliminateQR)  # QR: the variables mix [kg], [m], [N m]
        predicted = lin.error(gtsam.VectorValues.Zero(step)) - lin.error(step)
        if predicted < tolerance:
            return GNResult(values.retract(step), lin, it, True)
        if predicted < TRUST_DECREASE:
            values = values.retract(step)
            continue
        err = graph.error(values) if err is None else err
        for _ in range(12):
            trial = values.retract(step)
            new_err = graph.error(trial)
            if new_err <= err:
                break
            step = step.scale(0.5)
        values, err = trial, new_err
    return GNResult(values, graph.linearize(values), max_iterations, False)
