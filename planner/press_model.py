"""The press-and-pull onset in the tipping plane (docs/design.md, "Press-and-pull feasibility"): the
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

from core.outcomes import Outcome

G = 9.81


def _lever(h, a, psi):
    return h * np.cos(psi) + a * np.sin(psi)


def tip_force(m, x_c, h, a, F_p, g: float = G, psi: float = 0.0):
    """Pull T at tip onset [N]."""
    return (m * g * x_c + F_p * a) / _lever(h, a, psi)


def slide_force(m, mu_t, F_p, g: float = G, psi: float = 0.0):
    """Pull T at which the table lets go [N] (the press adds to the normal load)."""
    return mu_t * (m * g + F_p) / (np.cos(psi) + mu_t * np.sin(psi))


def finger_slip_force(mu_f, F_p, psi: float = 0.0):
    """Pull T at which the finger slides on the top face [N]."""
    return mu_f * F_p / (np.cos(psi) + mu_f * np.sin(psi))


def slide_margin(m, x_c, mu_t, h, a, g: float = G, psi: float = 0.0):
    """(alpha, beta) of T_slide - T_tip = alpha + beta F_p [N]."""
    d, L = np.cos(psi) + mu_t * np.sin(psi), _lever(h, a, psi)
    return mu_t * m * g / d - m * g * x_c / L, mu_t / d - a / L


def finger_margin(m, x_c, mu_f, h, a, g: float = G, psi: float = 0.0):
    """(alpha, beta) of T_slip - T_tip = alpha + beta F_p [N]."""
    L = _lever(h, a, psi)
    return -m * g * x_c / L, mu_f / (np.cos(psi) + mu_f * np.sin(psi)) - a / L


def pull_margin(m, x_c, h, a, pull_max: float, g: float = G, psi: float = 0.0):
    """(alpha, beta) of pull_max - T_tip = alpha + beta F_p [N]: the pull the arm and sensor allow."""
    L = _lever(h, a, psi)
    return pull_max - m * g * x_c / L, -a / L


def outcome(m, x_c, mu_t, mu_f, h, a, F_p, g: float = G, psi: float = 0.0, pull_max: float = math.inf):
    """What the pull meets first as it rises - tipped, table_slid, finger_slipped, or pull_limited
    when the arm's pull limit comes before any of them - and the pull force T there [N] (the
    analytic outcome model; scalars)."""
    forces = {Outcome.TIPPED: tip_force(m, x_c, h, a, F_p, g, psi),
              Outcome.TABLE_SLID: slide_force(m, mu_t, F_p, g, psi),
              Outcome.FINGER_SLIPPED: finger_slip_force(mu_f, F_p, psi)}
    first = min(forces, key=forces.get)
    if forces[first] > pull_max:
        return Outcome.PULL_LIMITED, float(pull_max)
    return first, float(forces[first])


def press_interval(m, x_c, mu_t, mu_f, h, a, pull_max: float = math.inf, margins=(0.0, 0.0, 0.0), g: float = G,
                   psi: float = 0.0):
    """Per sample, the presses [lo, hi] [N] with which the object tips first with the margins
    (slide, finger, pull) [N]: each condition alpha + beta F_p >= margin bounds F_p from below
    where beta > 0 and from above where beta < 0 (a press far from the edge, a > mu_t h, makes
    the table slide sooner; a harder press needs a harder pull). lo > hi: no press works.
    Arrays broadcast; shape of the samples each."""
    shape = np.broadcast(m, x_c, mu_t, mu_f, h, a, psi).shape
    lo, hi = np.zeros(shape), np.full(shape, np.inf)
    conditions = (slide_margin(m, x_c, mu_t, h, a, g, psi), finger_margin(m, x_c, mu_f, h, a, g, psi),
                  pull_margin(m, x_c, h, a, pull_max, g, psi) if math.isfinite(pull_max) else (np.ones(shape), 0.0))
    for (alpha, beta), margin in zip(conditions, margins):
        alpha, beta = np.broadcast_to(alpha - margin, shape), np.broadcast_to(beta, shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            flat_fails = (beta == 0) & (alpha < 0)  # no press changes it, and it fails
            lo = np.maximum(lo, np.where(beta > 0, -alpha / beta, np.where(flat_fails, np.inf, 0.0)))
            hi = np.minimum(hi, np.where(beta < 0, alpha / -beta, np.where(flat_fails, -np.inf, np.inf)))
    return lo, hi


def press_needed(m, x_c, mu_t, mu_f, h, a, pull_max: float = math.inf, margins=(0.0, 0.0, 0.0), g: float = G,
                 psi: float = 0.0):
    """The least F_p [N] with which the object tips first (press_interval's lo), inf where no
    press does. Arrays broadcast."""
    lo, hi = press_interval(m, x_c, mu_t, mu_f, h, a, pull_max, margins, g, psi)
    return np.where(lo <= hi, lo, np.inf)


def min_press_to_tip(m, x_c, mu_t, mu_f, h, a, g: float = G, psi: float = 0.0, pull_max: float = math.inf) -> float:
    """The least F_p [N] with which the object tips first (inf if none does)."""
    return float(press_needed(m, x_c, mu_t, mu_f, h, a, pull_max, g=g, psi=psi))
