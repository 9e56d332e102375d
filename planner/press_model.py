"""The press-and-pull onset in the tipping plane (DESIGN.md "Press-and-pull feasibility"): the
finger on the top face at height h [m], a [m] in from the pivot edge, presses F_p [N] down and
pulls along x_O. Pure functions; arrays broadcast (one object, or samples of a belief).

    tip onset          F_tip   = (m g x_c + F_p a) / h
    table slides first F_slide = mu_t (m g + F_p)            if F_slide <= F_tip
    finger slips first F_slip  = mu_f F_p                    if F_slip <= F_tip

Each margin below is affine in F_p, alpha + beta F_p [N], and positive when the object tips
first: the planner's chance constraints are on these."""
from __future__ import annotations

G = 9.81


def tip_force(m, x_c, h, a, F_p, g: float = G):
    """Pull force at tip onset [N]."""
    return (m * g * x_c + F_p * a) / h


def slide_force(m, mu_t, F_p, g: float = G):
    """Pull force at which the table lets go [N] (the press adds to the normal load)."""
    return mu_t * (m * g + F_p)


def finger_slip_force(mu_f, F_p):
    """Pull force at which the finger slides on the top face [N]."""
    return mu_f * F_p


def slide_margin(m, x_c, mu_t, h, a, g: float = G):
    """(alpha, beta) of F_slide - F_tip = alpha + beta F_p [N]."""
    return mu_t * m * g - m * g * x_c / h, mu_t - a / h


def finger_margin(m, x_c, mu_f, h, a, g: float = G):
    """(alpha, beta) of F_slip - F_tip = alpha + beta F_p [N]."""
    return -m * g * x_c / h, mu_f - a / h


def pull_margin(m, x_c, h, a, pull_max: float, g: float = G):
    """(alpha, beta) of pull_max - F_tip = alpha + beta F_p [N]: the pull the arm and sensor allow."""
    return pull_max - m * g * x_c / h, -a / h


def outcome(m, x_c, mu_t, mu_f, h, a, F_p, g: float = G):
    """What the pull meets first as it rises: "tipped", "table_slid" or "finger_slipped", and the
    peak pull force there [N] (the analytic outcome model; scalars)."""
    forces = {"tipped": tip_force(m, x_c, h, a, F_p, g), "table_slid": slide_force(m, mu_t, F_p, g),
              "finger_slipped": finger_slip_force(mu_f, F_p)}
    first = min(forces, key=forces.get)
    return first, float(forces[first])


def min_press_to_tip(m, x_c, mu_t, mu_f, h, a, g: float = G) -> float:
    """The least F_p [N] with which the object tips first (inf if none does): both margins >= 0."""
    lo = 0.0
    for alpha, beta in (slide_margin(m, x_c, mu_t, h, a, g), finger_margin(m, x_c, mu_f, h, a, g)):
        if beta > 0:
            lo = max(lo, -alpha / beta)
        elif alpha < 0:
            return float("inf")
    return float(lo)


def press_needed(m, x_c, mu_t, mu_f, h, a, pull_max: float, margins=(0.0, 0.0), g: float = G):
    """Per sample, the least F_p [N] with which the object tips first with the given margins
    (slide, finger) [N] and within pull_max; inf where none does. Arrays broadcast."""
    import numpy as np
    need = np.zeros(np.broadcast(m, x_c, mu_t, mu_f).shape)
    for (alpha, beta), margin in zip((slide_margin(m, x_c, mu_t, h, a, g), finger_margin(m, x_c, mu_f, h, a, g)),
                                     margins):
        alpha, beta = np.broadcast_to(alpha - margin, need.shape), np.broadcast_to(beta, need.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(beta > 0, -alpha / beta, np.where(alpha >= 0, 0.0, np.inf))
        need = np.maximum(need, bound)
    return np.where(tip_force(m, x_c, h, a, need, g) <= pull_max, need, np.inf)
