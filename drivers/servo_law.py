"""The force regulation that both arms (the sim's `SimRobot` and the real cell's `EgmArm`) run in
every servo period: an admittance along the press direction and springs along the yield
directions (docs/decisions/axis-spring.md). Pure: the arm supplies the force it measures along a
direction; the law returns the target moved by its offsets."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from core.interfaces import ServoCommand

# The pad (1e4 N/m) and the sim tip's contact (4e4 N/m) in series give 0.125 mm/N: the 60 N force
# limit needs 7.5 mm of offset. A clipped offset is counted: the press then falls short.
ADMITTANCE_M_PER_S_PER_N = 0.001
MAX_ADMITTANCE_OFFSET_M = 0.010


@dataclass
class ServoLaw:
    """State of the law between periods.

    gain_m_per_s_per_N: offset rate per newton of force error [m/(s N)].
    max_offset_m: bound on each offset [m]; a period that hits it along the press direction counts
        in `saturations`.
    offset_m: the current offset along the press direction [m].
    yield_offsets_m: the current offset along each yield direction, by index [m].
    """
    gain_m_per_s_per_N: float = ADMITTANCE_M_PER_S_PER_N
    max_offset_m: float = MAX_ADMITTANCE_OFFSET_M
    offset_m: float = 0.0
    yield_offsets_m: dict[int, float] = field(default_factory=dict)
    saturations: int = 0

    def reset(self) -> None:
        """No force regulation this period: the next one starts from the commanded target."""
        self.offset_m, self.yield_offsets_m = 0.0, {}

    def base_T_tip(self, command: ServoCommand, base_T_target: np.ndarray, dt_s: float,
                   force_along: Callable[[np.ndarray], float]) -> np.ndarray:
        """The tip target for this period. force_along(d) is the force the finger applies on the
        environment along the unit vector d [N]. Along the press direction the offset integrates
        the force error (command.force_N − measured); along each yield direction it integrates
        −(measured + yield_stiffness × offset), so the finger gives like a spring of that
        stiffness."""
        T = np.array(base_T_target, float, copy=True)
        if command.force_direction is not None:
            d = np.asarray(command.force_direction, float)
            d = d / np.linalg.norm(d)
            wanted = self.offset_m + self.gain_m_per_s_per_N * (command.force_N - force_along(d)) * dt_s
            self.offset_m = min(max(wanted, -self.max_offset_m), self.max_offset_m)
            self.saturations += int(self.offset_m != wanted)
            T[:3, 3] += self.offset_m * d
        else:
            self.offset_m = 0.0
        offsets = {}
        for i, d in enumerate(command.yield_directions or ()):
            d = np.asarray(d, float) / np.linalg.norm(d)
            o = self.yield_offsets_m.get(i, 0.0)
            o -= self.gain_m_per_s_per_N * (force_along(d) + command.yield_stiffness_N_per_m * o) * dt_s
            offsets[i] = min(max(o, -self.max_offset_m), self.max_offset_m)
            T[:3, 3] += offsets[i] * d
        self.yield_offsets_m = offsets
        return T
