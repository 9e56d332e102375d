"""Variable keys (gtsam symbol_shorthand). Object-level: one each; trial-level: indexed by trial."""
from __future__ import annotations

from dataclasses import dataclass

from gtsam.symbol_shorthand import B, D, K, M, O, R, U, W, X, Z

OBJECT_VARIABLES = {  # name -> (symbol, dim, unit, meaning)
    "m": (M, 1, "kg", "mass"),
    "x_c": (X, 1, "m", "CoM distance from the near edge, horizontal"),
    "z_c": (Z, 1, "m", "CoM height above the table"),
    "mu_t": (U, 1, "", "object-table friction coefficient"),
    "width": (W, 1, "m", "footprint width along x_O"),
}
TRIAL_VARIABLES = {
    "b": (B, 1, "N m", "hysteresis torque (pull +b, return -b)"),
    "delta": (D, 2, "m", "pivot offset from the vision pivot, (x_O, z_O)"),
    "drift": (K, 3, "N/s, N/s, N m/s", "sensor bias rate in {O}: f_x, f_z, tau_y"),
    "offset": (O, 3, "N, N, N m", "sensor bias at the tare in {O}: f_x, f_z, tau_y (stale tare)"),
    "radius": (R, 1, "m", "fingertip arc radius about the edge's rounding centre (the pivot when sharp)"),
}


@dataclass(frozen=True)
class Var:
    name: str
    trial: int | None  # None for object-level variables
    key: int
    dim: int

    @property
    def label(self) -> str:
        return self.name if self.trial is None else f"{self.name}[{self.trial}]"


def object_var(name: str) -> Var:
    sym, dim, *_ = OBJECT_VARIABLES[name]
    return Var(name, None, sym(0), dim)


def trial_var(name: str, trial: int) -> Var:
    sym, dim, *_ = TRIAL_VARIABLES[name]
    return Var(name, trial, sym(trial), dim)
