"""The press planner: which press point, press force and pull direction make the object tip
before it slides and before the finger slips, with probability >= 1 - epsilon under the belief,
within the force, moment and pull limits (DESIGN.md "Press-and-pull feasibility";
planner.press_model has the onset with the pull tilted up by psi).

Multiplied out by their (positive) denominators, the three conditions - no table slide, no
finger slip, the pull within its limit - are margins linear in a few products of the unknowns,
phi = (1, mu_t m, mu_t, m x_c, mu_t m x_c, mu_f, mu_f m x_c), with coefficients c(F_p, psi; h, a).
Each gets the second-moment chance constraint

    c . E[phi] - kappa sqrt(c' Cov[phi] c) >= 0,

with E and Cov over the belief's samples. One CasADi (ipopt) problem over every candidate at
once - a press F_k, a pull angle psi_k and the kappa t_k it reaches, t_k capped at the target - is
built once as a parametric nlpsol and called per plan: it maximises each candidate's t_k and,
once at the target, lowers its load. A candidate meets the target where t_k reaches it; the
least load among those is the plan. The check step then sets the press at each such point and
pull angle to what the belief's samples need with 1 - epsilon (exact under the belief, where the
second-moment bound is conservative or, for a skewed belief, short). When no point meets the
target (before Mode 2 the belief can be broad: Mode 1 measures mu_t m, not m), the best effort
is the press with the least expected force, said so with the reasons."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.stats import norm

from planner import press_model as pm
from planner.belief import Belief

CONDITIONS = ("table_slide", "finger_slip", "pull_limit")


@dataclass(frozen=True)
class PlannerSettings:
    epsilon: float = 0.05  # allowed probability that the attempt does not tip
    press_min_N: float = 1.0  # the admittance holds a press no lighter than this
    press_max_N: float = 30.0  # F_max: finger shear strength, sensor and arm limits, top-face deformation
    moment_max_Nm: float = 1.5  # resistive moment F_p a the top face may take
    pull_max_N: float = 40.0  # the pull the arm and the F/T sensor allow
    margins_N: tuple[float, float, float] = (0.2, 0.2, 0.0)  # required margins (slide, finger, pull)
    max_candidates: int = 16  # the problem's size (more candidates: the nearest to the edge)
    # The pull's direction: the arc's tangent at the press point, tilted up from x_O by atan(a/h)
    # (the finger follows the circle about the pivot while the admittance holds the press along
    # z); a controller that can tilt its pull lets it turn this far either way of the tangent.
    pull_turn_deg: float = 0.0
    p_try_min: float = 0.05  # a best effort below this chance of tipping is not tried
    # where 1 - epsilon is out of reach (a broad belief before Mode 2), the least expected force
    # with at least this chance of tipping first: a failure measures the mode that failed
    best_effort_p: float = 0.6
    attempt_cost_N: float = 5.0  # what one more attempt costs against pressing harder, in N of press


@dataclass(frozen=True)
class PressPlan:
    feasible: bool  # worth an attempt: p_tip >= p_try_min
    meets_target: bool  # p_tip >= 1 - epsilon
    candidate: int | None  # index into the candidates given
    h: float | None  # [m]
    a: float | None  # [m]
    press_N: float | None
    pull_angle_rad: float  # the pull's tilt up from x_O (negative: down, into the table)
    p_tip: float  # sampled probability that the pull tips the object first, within the pull limit
    p_fail: dict  # per condition: sampled probability that it is violated
    solver_status: str
    reasons: tuple[str, ...] = ()  # when infeasible: what fails and what would help
    solve_ms: float = 0.0
    press_bound_N: float | None = None  # the problem's own press (its second-moment bound) at that point


class PressPlanner:
    """Build once; plan(belief, candidates) per attempt."""

    def __init__(self, settings: PlannerSettings = PlannerSettings()):
        self.s = settings
        K = settings.max_candidates
        F, psi, t = ca.MX.sym("F", K), ca.MX.sym("psi", K), ca.MX.sym("t", K)
        h, a = ca.MX.sym("h", K), ca.MX.sym("a", K)
        mean_phi, cov_phi = ca.MX.sym("mean_phi", 7), ca.MX.sym("cov_phi", 7, 7)
        margin = ca.MX.sym("margin", 3)
        g = []
        for k in range(K):
            for c in self.features(F[k], psi[k], h[k], a[k], margin, settings.pull_max_N):
                g.append(ca.dot(c, mean_phi) - t[k] * ca.sqrt(ca.dot(c, ca.mtimes(cov_phi, c)) + 1e-12))
        # the press and a pull tilted down load the top: their sum (at the mean pull) within F_max
        mean_tip = (pm.G * mean_phi[3] + a * F) / (h * ca.cos(psi) + a * ca.sin(psi))
        load = F - ca.sin(psi) * mean_tip  # the normal force on the top face at onset
        g.append(load)
        x = ca.vertcat(F, psi, t)
        p = ca.vertcat(h, a, mean_phi, ca.vec(cov_phi), margin)
        # at the target the load goes down: a z-score gains ~0.1 per N, far above this price
        objective = ca.sum1(-t + 1e-3 * (load + F) / settings.press_max_N)
        nlp = {"x": x, "p": p, "f": objective, "g": ca.vertcat(*g)}
        opts = {"expand": True, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 200,
                "ipopt.tol": 1e-8}
        self._solver = ca.nlpsol("press_plan", "ipopt", nlp, opts)
        self._K = K

    @staticmethod
    def features(F, psi, h, a, margin, pull_max: float, g: float = pm.G) -> list:
        """The three margins' coefficients over phi = (1, mu_t m, mu_t, m x_c, mu_t m x_c, mu_f,
        mu_f m x_c): no table slide, no finger slip, pull within pull_max, each with its
        required margin [N] (casadi or numpy scalars)."""
        cos, sin = (ca.cos, ca.sin) if isinstance(psi, (ca.MX, ca.SX)) else (np.cos, np.sin)
        c, s = cos(psi), sin(psi)
        L = h * c + a * s
        slide = [-a * F * c - margin[0] * L * c, g * L, F * L - a * F * s - margin[0] * L * s, -g * c, -g * s, 0, 0]
        finger = [-a * F * c - margin[1] * L * c, 0, 0, -g * c, 0, F * L - a * F * s - margin[1] * L * s, -g * s]
        pull = [(pull_max - margin[2]) * L - a * F, 0, 0, -g, 0, 0, 0]
        if isinstance(psi, (ca.MX, ca.SX)):
            return [ca.vertcat(*v) for v in (slide, finger, pull)]
        return [np.array(v, float) for v in (slide, finger, pull)]

    # ---- the belief's side ---------------------------------------------------------------------
    @staticmethod
    def phi(b: Belief) -> np.ndarray:
        """phi per sample. shape=(N, 7)."""
        mx = b.m * b.x_c
        return np.column_stack([np.ones(len(b.m)), b.mu_t * b.m, b.mu_t, mx, b.mu_t * mx, b.mu_f, b.mu_f * mx])

    def probabilities(self, b: Belief, h: float, a: float, F_p: float, psi: float = 0.0) -> tuple[float, dict]:
        """(P(tips first within the pull limit), per condition P(violated)) over the samples."""
        s = self.s
        margins = (pm.slide_margin(b.m, b.x_c, b.mu_t, h, a, b.g, psi), pm.finger_margin(b.m, b.x_c, b.mu_f, h, a, b.g, psi),
                   pm.pull_margin(b.m, b.x_c, h, a, s.pull_max_N, b.g, psi))
        ok, fail = [], {}
        for name, (alpha, beta) in zip(CONDITIONS, margins):
            good = alpha + beta * F_p >= 0.0
            ok.append(good)
            fail[name] = float(b.weights @ ~good)
        return float(b.weights @ np.logical_and.reduce(ok)), fail

    # ---- solve and check ----------------------------------------------------------------------
    def plan(self, belief: Belief, candidates: list[tuple[float, float]]) -> PressPlan:
        """candidates: (h, a) [m] of the press points perception offers (ordered by a)."""
        t0 = time.perf_counter()
        s, K = self.s, self._K
        cand = list(candidates)[:K]
        if not cand:
            return PressPlan(False, False, None, None, None, None, 0.0, 0.0, {}, "not solved",
                             ("no press candidates: the top face is not level or too small for the fingertip",))
        hs = np.full(K, cand[0][0])
        as_ = np.full(K, cand[0][1])
        hs[:len(cand)], as_[:len(cand)] = zip(*cand)  # padding rows repeat the first candidate
        upper = np.array([max(s.press_min_N, min(s.press_max_N, s.moment_max_Nm / a if a > 0 else s.press_max_N))
                          for a in as_])
        phi = self.phi(belief)
        mean_phi = belief.weights @ phi
        d = phi - mean_phi
        cov_phi = (d * belief.weights[:, None]).T @ d
        p = np.r_[hs, as_, mean_phi, cov_phi.T.ravel(), s.margins_N]
        target = np.full(K, kappa_for(s.epsilon))
        tangent = np.arctan2(as_, hs)
        turn = math.radians(s.pull_turn_deg)
        lbx = np.r_[np.full(K, s.press_min_N), tangent - turn, np.full(K, -50.0)]
        lbg = np.r_[np.zeros(3 * K), np.full(K, -np.inf)]
        ubg = np.r_[np.full(3 * K, np.inf), upper]
        r = self._solver(x0=np.r_[upper, tangent, np.zeros(K)], p=p, lbx=lbx,
                         ubx=np.r_[upper, tangent + turn, target], lbg=lbg, ubg=ubg)
        status = self._solver.stats()["return_status"]
        solved = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        x = np.asarray(r["x"]).ravel()
        F, psi, t = x[:K], x[K:2 * K], x[2 * K:]
        # check: at each point and pull angle the problem chose, the press the belief's samples
        # need with 1 - epsilon (exact under the belief; the second-moment bound is conservative
        # or, for a skewed belief, short); the least load among those within the limits
        best, force, angle, least = None, math.nan, 0.0, math.inf
        for k in range(len(cand)):
            if t[k] < target[k] - 1e-6:
                continue
            need = pm.press_needed(belief.m, belief.x_c, belief.mu_t, belief.mu_f, hs[k], as_[k], s.pull_max_N,
                                   s.margins_N[:2], belief.g, psi[k])
            F_q = max(s.press_min_N, _weighted_quantile(need, belief.weights, 1 - s.epsilon))
            load = F_q - math.sin(psi[k]) * float(belief.weights @ pm.tip_force(
                belief.m, belief.x_c, hs[k], as_[k], F_q, belief.g, psi[k]))
            if F_q <= upper[k] and load <= upper[k] and load < least:
                best, force, angle, least = k, F_q, float(psi[k]), load
        if best is None:  # 1 - epsilon out of reach: the press with the least expected force, along the tangent
            best, force = self._best_effort(belief, cand, upper)
            angle = float(tangent[best])
        h, a = cand[best]
        ms = 1e3 * (time.perf_counter() - t0)
        p_tip, p_fail = self.probabilities(belief, h, a, force, angle)
        meets_target = solved and p_tip >= 1 - s.epsilon
        reasons = () if meets_target else self._why_not(belief, cand, upper)
        if not solved:
            reasons = (f"the solver stopped with {status}",) + reasons
        return PressPlan(solved and p_tip >= s.p_try_min, meets_target, best, h, a, force, angle, p_tip, p_fail,
                         status, reasons, ms, float(F[best]) if t[best] >= target[best] - 1e-6 else None)

    def _best_effort(self, b: Belief, cand: list[tuple[float, float]], upper: np.ndarray) -> tuple[int, float]:
        """Where no press tips with 1 - epsilon (a broad belief before Mode 2: Mode 1 measures
        mu_t m, not m): the press point with the best chance at its largest allowed press, and on
        it the press whose attempt costs the least force in expectation - its own, and if it
        fails one more attempt at what the samples that failed need, plus attempt_cost_N - with
        a chance of at least best_effort_p (or what the point reaches). A failure measures the
        failing mode (a slide: mu_t (m g + F_p); a slip: mu_f F_p), so the next plan is
        sharper. (candidate index, press [N])."""
        s = self.s
        curves = []
        for k, (h, a) in enumerate(cand):
            need = pm.press_needed(b.m, b.x_c, b.mu_t, b.mu_f, h, a, s.pull_max_N, s.margins_N[:2], b.g,
                                   math.atan2(a, h))  # the pull along the arc's tangent
            order = np.argsort(need)
            F, w = need[order], b.weights[order]
            P = np.cumsum(w)  # the chance of tipping with a press of F[i]
            ok = (F >= s.press_min_N) & (F <= upper[k])
            curves.append((F, w, P, ok, float(P[ok].max()) if ok.any() else 0.0))
        reach = max(c[4] for c in curves)
        best, best_cost, force = 0, np.inf, float(upper[0])
        for k, (F, w, P, ok, r) in enumerate(curves):
            if r < reach - 0.01:
                continue
            later = np.minimum(F, s.press_max_N)  # a sample needing more than any press: an attempt at the limit
            tail = np.sum(w * later) - np.cumsum(w * later)
            next_force = tail / np.maximum(1 - P, 1e-12)
            cost = F + (1 - P) * (s.attempt_cost_N + next_force)
            allowed = ok & (P >= min(s.best_effort_p, r - 0.02))
            if allowed.any():
                i = int(np.argmin(np.where(allowed, cost, np.inf)))
                if cost[i] < best_cost:
                    best, best_cost, force = k, float(cost[i]), float(F[i])
        return best, max(force, s.press_min_N)

    def _why_not(self, b: Belief, cand: list[tuple[float, float]], upper: np.ndarray) -> tuple[str, ...]:
        """At each candidate's largest allowed press, which condition fails most often, and what
        would help."""
        worst = {}
        for k, (h, a) in enumerate(cand):
            _, fail = self.probabilities(b, h, a, upper[k], math.atan2(a, h))
            name = max(fail, key=fail.get)
            worst.setdefault(name, []).append((k, fail[name]))
        help_ = {
            "table_slide": "the table slides before the object tips even at the largest press: press nearer the edge "
                           "(a < mu_t h) or on a higher face, tip over another edge (a smaller x_c), or accept "
                           "Mode 1's mu_t m alone",
            "finger_slip": "the finger slips before the object tips: it needs F_p >= m g x_c / (mu_f h - a) beyond "
                           f"F_max {self.s.press_max_N:.0f} N or the moment bound; a grippier fingertip, a higher press "
                           "point, or larger limits",
            "pull_limit": f"tipping needs a pull above the {self.s.pull_max_N:.0f} N the arm and sensor allow: a higher "
                          "press point or another edge"}
        out = []
        for name, ks in sorted(worst.items(), key=lambda kv: -max(p for _, p in kv[1])):
            p = max(p for _, p in ks)
            out.append(f"{name}: violated with probability up to {p:.0%} at {len(ks)} of {len(cand)} press points; "
                       + help_[name])
        return tuple(out)


def _weighted_quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    """The q quantile of samples x with weights w (inf where the mass beyond is inf)."""
    order = np.argsort(x)
    c = np.cumsum(w[order])
    return float(x[order][min(int(np.searchsorted(c, q * c[-1])), len(x) - 1)])


def paper_rule_forces(start_N: float = 5.0, factor: float = 1.25):
    """The paper's schedule: 5 N, then x1.25 after each attempt that slid or slipped."""
    F = start_N
    while True:
        yield F
        F *= factor


def kappa_for(epsilon: float) -> float:
    return float(norm.ppf(1 - epsilon / 3)) if 0 < epsilon < 1 else math.nan
