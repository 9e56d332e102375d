"""Mode 1: Coulomb balance at slip onset of a push."""
from __future__ import annotations


def slip_force(mu_t: float, m: float, f_down: float, g: float) -> float:
    """Tangential push force [N] at slip onset: mu_t (m g + f_down); f_down [N] is the downward
    component of the applied force."""
    return mu_t * (m * g + f_down)
