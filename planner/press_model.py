"""The press-and-pull onset in the tipping plane (DESIGN.md "Press-and-pull feasibility"): the
finger on the top face at height h [m], a [m] in from the pivot edge, presses F_p [N] down and
pulls with T along x_O tilted up by psi [rad] (psi = 0: DESIGN's horizontal pull F_u). Pure
functions; arrays broadcast (one object, or samples of a belief). With c = cos psi, s = sin psi:

    tip onset          T_tip   = (m g x_c + F_p a) / (h c + a s)
    table slides first T_slide = mu_t (m g + F_p) / (c + mu_t s)   if T_slide <= T_tip
    finger slips first T_slip  = mu_f F_p / (c + mu_f s)            if T_slip <= T_tip

(a pull tilted up lengthens the tipping lever by a s and unloads the table and the finger by
T s). Each margin below is affine in F_p at a given psi, alpha + beta F_p [N], and positive when
the object tips first."""
from __future__ import annotations

import math

import numpy as np

G = 9.81


def _lever(h, a, psi):
    return h * math.cos(psi) + a * math.sin(psi)


def tip_force(m, x_c, h, a, F_p, g: float = G, psi: float = 0.0):
    """Pull T at tip onset [N]."""
    return (m * g * x_c + F_p * a) / _lever(h, a, psi)


def slide_force(m, mu_t, F_p, g: float = G, psi: float = 0.0):
    """Pull T at which the table lets go [N] (the press adds to the normal load)."""
    return mu_t * (m * g + F_p) / (math.cos(psi) + mu_t * math.sin(psi))


def finger_slip_force(mu_f, F_p, psi: float = 0.0):
    """Pull T at which the finger slides on the top face [N]."""
    return mu_f * F_p / (math.cos(psi) + mu_f * math.sin(psi))


def slide_margin(m, x_c, mu_t, h, a, g: float = G, psi: float = 0.0):
    """(alpha, beta) of T_slide - T_tip = alpha + beta F_p [N]."""
    d, L = math.cos(psi) + mu_t * math.sin(psi), _lever(h, a, psi)
    return mu_t * m * g / d - m * g * x_c / L, mu_t / d - a / L


def finger_margin(m, x_c, mu_f, h, a, g: float = G, psi: float = 0.0):
    """(alpha, beta) of T_slip - T_tip = alpha + beta F_p [N]."""
    L = _lever(h, a, psi)
    return -m * g * x_c / L, mu_f / (math.cos(psi) + mu_f * math.sin(psi)) - a / L


def pull_margin(m, x_c, h, a, pull_max: float, g: float = G, psi: float = 0.0):
    """(alpha, beta) of pull_max - T_tip = alpha + beta F_p [N]: the pull the arm and sensor allow."""
    L = _lever(h, a, psi)
    return pull_max - m * g * x_c / L, -a / L


def outcome(m, x_c, mu_t, mu_f, h, a, F_p, g: float = G, psi: float = 0.0):
    """What the pull meets first as it rises: "tipped", "table_slid" or "finger_slipped", and the
    pull force T there [N] (the analytic outcome model; scalars)."""
    forces = {"tipped": tip_force(m, x_c, h, a, F_p, g, psi), "table_slid": slide_force(m, mu_t, F_p, g, psi),
              "finger_slipped": finger_slip_force(mu_f, F_p, psi)}
    first = min(forces, key=forces.get)
    return first, float(forces[first])


def press_needed(m, x_c, mu_t, mu_f, h, a, pull_max: float = math.inf, margins=(0.0, 0.0), g: float = G,
                 psi: float = 0.0):
    """The least F_p [N] with which the object tips first with the given margins (slide,
    finger) [N] and within pull_max; inf where none does. Arrays broadcast."""
    shape = np.broadcast(m, x_c, mu_t, mu_f).shape
    need = np.zeros(shape)
    for (alpha, beta), margin in zip((slide_margin(m, x_c, mu_t, h, a, g, psi), finger_margin(m, x_c, mu_f, h, a, g, psi)),
                                     margins):
        alpha, beta = np.broadcast_to(alpha - margin, shape), np.broadcast_to(beta, shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(beta > 0, -alpha / beta, np.where(alpha >= 0, 0.0, np.inf))
        need = np.maximum(need, bound)
    with np.errstate(invalid="ignore"):
        return np.where(tip_force(m, x_c, h, a, need, g, psi) <= pull_max, need, np.inf)


def min_press_to_tip(m, x_c, mu_t, mu_f, h, a, g: float = G, psi: float = 0.0) -> float:
    """The least F_p [N] with which the object tips first (inf if none does): both margins >= 0."""
    return float(press_needed(m, x_c, mu_t, mu_f, h, a, g=g, psi=psi))
