"""Draws from the posterior for domain randomisation: (m, x_c, z_c, mu_t) jointly Gaussian with the
report's covariance (their correlations are strong: m and mu_t share m's error), each checked
loadable as a body; a draw that is not (mass or friction <= 0, CoM outside the mesh) is drawn
again and counted."""
from __future__ import annotations

import numpy as np

from fgtip.export.asset import Body, ExportError, Geometry, Values, body

MAX_TRIES = 100  # draws per kept draw before giving up


def posterior_draws(mean: Values, cov: np.ndarray, names: list[str], geometry: Geometry, n: int, seed: int,
                    name: str, inertia: np.ndarray | None = None) -> tuple[list[Body], int]:
    """(n loadable bodies drawn from N(mean, cov) over names, the number of draws refused).
    Variables not in names keep their mean (mu_t given on the command line)."""
    rng = np.random.default_rng(seed)
    mu = np.array([getattr(mean, k) for k in names])
    out, refused = [], 0
    while len(out) < n:
        if refused > MAX_TRIES * n:
            raise ExportError(f"{name}: {refused} of the posterior's draws are not loadable bodies; "
                              "the posterior is too wide for an asset")
        x = rng.multivariate_normal(mu, cov, method="eigh") if names else mu
        v = Values(**{**mean.as_dict(), **dict(zip(names, map(float, x)))})
        try:
            out.append(body(name, v, geometry, inertia))
        except ExportError:
            refused += 1
    return out, refused
