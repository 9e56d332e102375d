"""Gauss-Newton over graph.linearize with step halving.

gtsam's Python optimizers copy the whole Values on every CustomFactor callback; this loop calls
linearize once per iteration instead (DESIGN.md, measured costs)."""
from __future__ import annotations

from dataclasses import dataclass

import gtsam


@dataclass(frozen=True)
class GNResult:
    values: gtsam.Values
    error: float
    iterations: int
    converged: bool


def gauss_newton(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, max_iterations: int = 30,
                 rel_tol: float = 1e-9, abs_tol: float = 1e-12) -> GNResult:
    err = graph.error(values)
    for it in range(1, max_iterations + 1):
        step = graph.linearize(values).optimize(gtsam.EliminateQR)  # QR: mixed scales [m, kg, N m]
        for _ in range(12):
            trial = values.retract(step)
            new_err = graph.error(trial)
            if new_err <= err * (1 + 1e-12):
                break
            step = step.scale(0.5)
        else:
            return GNResult(values, err, it, converged=True)  # no descent left at this precision
        decrease = err - new_err
        values, err = trial, new_err
        if decrease <= rel_tol * err + abs_tol:
            return GNResult(values, err, it, converged=True)
    return GNResult(values, err, max_iterations, converged=False)
