"""The posterior over the object's parameters and the values derived from it (delta method)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fgtip.graph.interval import Z95, half_width

UNITS = {"m": "kg", "z_c": "m", "x_c": "m", "mu_t": "", "theta_star": "rad", "width": "m",
         "m_x_c": "kg m", "m_z_c": "kg m"}


@dataclass(frozen=True)
class Estimate:
    mean: float | None
    sd: float | None  # of the whole error, uniform terms included
    unit: str
    identified: bool = True
    uniform: tuple[float, ...] = ()  # half-widths of the error's uniform terms (fgtip.graph.interval)

    @property
    def ci95(self) -> list[float] | None:
        """The central 95 % interval: +-1.96 SD, or narrower where uniform terms make the error's
        tails shorter than a Gaussian's."""
        if self.mean is None:
            return None
        h = half_width(self.sd, self.uniform) if self.uniform else Z95 * self.sd
        return [self.mean - h, self.mean + h]

    def as_dict(self) -> dict:
        d = {"mean": self.mean, "sd": self.sd, "ci95": self.ci95, "unit": self.unit}
        if not self.identified:
            d["identified"] = False
        return d


@dataclass(frozen=True)
class Posterior:
    """Gaussian posterior over named object-level variables.

    When m is not identified (one pivot, no x_c prior) the graph was solved with x_c pinned to
    1 m (a gauge), so only the combinations m*x_c, m*z_c and theta* carry meaning."""

    names: tuple[str, ...]
    mean: np.ndarray  # shape=(k,)
    cov: np.ndarray  # shape=(k, k)
    identified: bool
    x_c_source: str | None  # "prior" | "two_pivots" | "given" | None when not identified
    nuisance: dict = field(default_factory=dict)  # per-trial b, delta, drift, radius and SDs
    noise: dict = field(default_factory=dict)  # fitted noise scales
    iterations: int = 0
    converged: bool = True
    near_defined: bool = True  # False: far-edge trials only and m not identified, so theta* and
    # m*x_c (near-edge quantities) are not observed; m*z_c still is
    uniform: np.ndarray | None = None  # shape=(n, k): rows v, an error v u with u ~ U(-1, 1) that
    # cov already holds as v v' / 3 (a declared range taken at its middle; fgtip.graph.interval)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def derived(self, f, grad: dict[str, float]) -> tuple[float, float, tuple[float, ...]]:
        """(value, SD, uniform half-widths) of f by the delta method."""
        g = np.zeros(len(self.names))
        for n, v in grad.items():
            g[self.index(n)] = v
        return f, float(math.sqrt(max(g @ self.cov @ g, 0.0))), self._half_widths(g)

    def _half_widths(self, g: np.ndarray) -> tuple[float, ...]:
        if self.uniform is None or not len(self.uniform):
            return ()
        return tuple(float(abs(a)) for a in self.uniform @ g)

    def estimate(self, name: str) -> Estimate:
        unit = UNITS.get(name, "")
        v = {n: self.mean[i] for i, n in enumerate(self.names)}
        if name in ("theta_star", "m_x_c") and not self.near_defined:
            return Estimate(None, None, unit, identified=False)
        if name == "theta_star":
            x, z = v["x_c"], v["z_c"]
            r2 = x * x + z * z
            mean, sd, u = self.derived(math.atan2(x, z), {"x_c": z / r2, "z_c": -x / r2})
            return Estimate(mean, sd, unit, uniform=u)
        if name in ("m_x_c", "m_z_c"):
            other = name[2:]
            mean, sd, u = self.derived(v["m"] * v[other], {"m": v[other], other: v["m"]})
            return Estimate(mean, sd, unit, uniform=u)
        if not self.identified and name in ("m", "x_c", "z_c", "mu_t"):
            return Estimate(None, None, unit, identified=False)
        if name not in self.names:
            return Estimate(None, None, unit, identified=False)
        i = self.index(name)
        e_i = np.eye(len(self.names))[i]
        return Estimate(float(self.mean[i]), float(math.sqrt(max(self.cov[i, i], 0.0))), unit,
                        uniform=self._half_widths(e_i))

    def estimates(self) -> dict[str, Estimate]:
        out = {n: self.estimate(n) for n in ("m", "z_c", "x_c", "mu_t", "theta_star")}
        out["m_x_c"] = self.estimate("m_x_c")
        out["m_z_c"] = self.estimate("m_z_c")
        return out
