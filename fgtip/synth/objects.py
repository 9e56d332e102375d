"""Objects with known truth for synthetic trials: the paper's four (docs/design.md's Table 2) and more."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SynthObject:
    name: str
    m: float  # [kg]
    x_c: float  # CoM distance from the near edge [m]
    z_c: float  # CoM height [m]
    mu_t: float  # object-table friction
    width: float  # footprint along the tipping direction [m]
    top_height: float  # press height above the table [m]
    edge_radius: float = 0.0  # rounding of the base edges [m]: the object rolls on them


PAPER_OBJECTS = {
    "box": SynthObject("box", 0.676, 0.050, 0.150, 0.156, 0.100, 0.300),
    "heart": SynthObject("heart", 0.239, 0.0458, 0.100, 0.256, 0.0916, 0.200),
    "flashlight": SynthObject("flashlight", 0.387, 0.028, 0.0938, 0.240, 0.056, 0.190),
    "monitor": SynthObject("monitor", 5.040, 0.060, 0.232, 0.643, 0.200, 0.530),
}

# Spanning the range: 0.15-5 kg, z_c 0.08-0.25 m, mu_t 0.1-0.7.
RANGE_OBJECTS = {
    "light_low": SynthObject("light_low", 0.15, 0.040, 0.080, 0.10, 0.080, 0.16),
    "mid_tall": SynthObject("mid_tall", 1.20, 0.060, 0.250, 0.45, 0.120, 0.45),
    "heavy_grippy": SynthObject("heavy_grippy", 5.00, 0.080, 0.180, 0.70, 0.160, 0.36),
    # CoM off the footprint's middle: the far-edge arm W - x_c differs from x_c.
    "asym": SynthObject("asym", 0.90, 0.035, 0.120, 0.30, 0.100, 0.25),
}

OBJECTS = {**PAPER_OBJECTS, **RANGE_OBJECTS}
