"""Tipping an object over its far edge with a push high on its near face: what a tall object
needs when the limits rule out a far press (a monitor: its screen's top is 0.12 m from the base's
far edge, so the press that keeps the finger from slipping exceeds the resistive-moment bound).
A horizontal push at height h over the far edge, x' = W - x_c behind the CoM, tips the object
once F h = m g x' (docs/design.md's tip onset with no press) - before the table slides where
mu_t > x' / h, and within the pull limit where m g x' / h < pull_max. No finger friction is
needed: the push is along the face's normal."""
from __future__ import annotations

from dataclasses import dataclass

from planner.belief import Belief


@dataclass(frozen=True)
class PushOverPlan:
    h: float  # push height above the table [m]
    p_tip: float  # the belief's probability that it tips before sliding, within the pull limit
    force_N: float  # the belief's mean onset force [N]
    feasible: bool
    reason: str = ""


def plan_push_over(belief: Belief, h: float, pull_max_N: float, p_try_min: float = 0.05) -> PushOverPlan:
    """belief: in the far edge's frame (its x_c column is x' = W - x_c)."""
    m, x, mu_t = belief.m, belief.x_c, belief.mu_t
    force = m * belief.g * x / h
    tips = (mu_t * h > x) & (force < pull_max_N)
    p = float(belief.weights @ tips)
    mean_force = float(belief.weights @ force)
    if p >= p_try_min:
        return PushOverPlan(h, p, mean_force, True)
    slides = float(belief.weights @ (mu_t * h <= x))
    why = (f"a push {1e3 * h:.0f} mm high tips the object with a chance of {p:.0%}: it slides first with "
           f"{slides:.0%} (mu_t below x'/h), or needs more than the {pull_max_N:.0f} N pull limit")
    return PushOverPlan(h, p, mean_force, False, why)
