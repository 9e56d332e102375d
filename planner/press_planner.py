"""The press planner: which press point and press force make the object tip before it slides and
before the finger slips, with probability >= 1 - epsilon under the belief, within the force,
moment and pull limits (DESIGN.md "Press-and-pull feasibility").

Each condition is a margin alpha + beta F_p [N] whose coefficients are random under the belief
(planner.press_model). Its chance constraint is the second-moment one,

    E[margin](F) - kappa sqrt(Var[margin](F)) >= margin_min,

with the moments taken over the belief's samples. One CasADi (ipopt) problem over every
candidate at once - a force F_k and a reached kappa t_k each, t_k capped at the target - is built
once as a parametric nlpsol and called per plan: it maximises each candidate's t_k and, once at
the target, lowers its force. A candidate meets the target where t_k reaches it; the least force
among those is the plan. When none does (before Mode 2 the belief can be broad: Mode 1 measures
mu_t m, not m), the candidate with the highest t_k is the best effort, said so with the reasons.
The check step counts, over the same samples, how often the chosen plan tips first; where the
normal approximation falls short of 1 - epsilon (a skewed belief) the target is raised for that
candidate and the problem solved again."""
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
    kappa_step: float = 0.5  # raised by this when the sampled check falls short
    max_resolves: int = 4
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
    p_tip: float  # sampled probability that the pull tips the object first, within the pull limit
    p_fail: dict  # per condition: sampled probability that it is violated
    solver_status: str
    reasons: tuple[str, ...] = ()  # when infeasible: what fails and what would help
    solve_ms: float = 0.0
    resolves: int = 0


class PressPlanner:
    """Build once; plan(belief, candidates) per attempt."""

    def __init__(self, settings: PlannerSettings = PlannerSettings()):
        self.s = settings
        K = settings.max_candidates
        F = ca.MX.sym("F", K)
        t = ca.MX.sym("t", K)  # the kappa each candidate reaches
        moments = ca.MX.sym("moments", K, 15)  # per condition: E alpha, E beta, V alpha, C(alpha, beta), V beta
        margin = ca.MX.sym("margin", 3)
        g = []
        for j in range(3):
            ea, eb, va, cab, vb = (moments[:, 5 * j + i] for i in range(5))
            mean = ea + eb * F
            var = va + 2 * cab * F + vb * F ** 2
            g.append(mean - margin[j] - t * ca.sqrt(var + 1e-9))
        x = ca.vertcat(F, t)
        p = ca.vertcat(ca.vec(moments), margin)
        # at the target the force goes down: a z-score gains ~0.1 per N, far above this price
        objective = ca.sum1(-t + 1e-3 * F / settings.press_max_N)
        nlp = {"x": x, "p": p, "f": objective, "g": ca.vertcat(*g)}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 200,
                "ipopt.tol": 1e-8}
        self._solver = ca.nlpsol("press_plan", "ipopt", nlp, opts)
        self._K = K

    # ---- build the parameters ----------------------------------------------------------------
    def _coefficients(self, b: Belief, h: float, a: float) -> list[tuple[np.ndarray, np.ndarray]]:
        return [pm.slide_margin(b.m, b.x_c, b.mu_t, h, a, b.g), pm.finger_margin(b.m, b.x_c, b.mu_f, h, a, b.g),
                pm.pull_margin(b.m, b.x_c, h, a, self.s.pull_max_N, b.g)]

    def _moments(self, b: Belief, h: float, a: float) -> np.ndarray:
        w = b.weights
        out = []
        for alpha, beta in self._coefficients(b, h, a):
            beta = np.broadcast_to(beta, alpha.shape)
            ea, eb = w @ alpha, w @ beta
            da, db = alpha - ea, beta - eb
            out += [ea, eb, w @ da ** 2, w @ (da * db), w @ db ** 2]
        return np.array(out)

    def probabilities(self, b: Belief, h: float, a: float, F_p: float) -> tuple[float, dict]:
        """(P(tips first within the pull limit), per condition P(violated)) over the samples."""
        ok = []
        fail = {}
        for name, (alpha, beta), m_min in zip(CONDITIONS, self._coefficients(b, h, a), (0.0, 0.0, 0.0)):
            good = alpha + beta * F_p >= m_min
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
            return PressPlan(False, False, None, None, None, None, 0.0, {}, "not solved",
                             ("no press candidates: the top face is not level or too small for the fingertip",))
        moments = np.zeros((K, 15))
        moments[:, [0, 5, 10]] = 1e3  # padding rows: trivially satisfied
        upper = np.full(K, s.press_min_N)
        for k, (h, a) in enumerate(cand):
            moments[k] = self._moments(belief, h, a)
            upper[k] = max(s.press_min_N, min(s.press_max_N, s.moment_max_Nm / a if a > 0 else s.press_max_N))
        target = np.full(K, kappa_for(s.epsilon))
        p = np.r_[moments.T.ravel(), s.margins_N]
        status, resolves, best = "", 0, 0
        for resolves in range(s.max_resolves + 1):
            r = self._solver(x0=np.r_[upper, np.zeros(K)], p=p, lbx=np.r_[np.full(K, s.press_min_N), np.full(K, -50.0)],
                             ubx=np.r_[upper, target], lbg=0.0, ubg=np.inf)
            status = self._solver.stats()["return_status"]
            x = np.asarray(r["x"]).ravel()
            F, t = x[:K], x[K:]
            meets = [k for k in range(len(cand)) if t[k] >= target[k] - 1e-6]
            best = min(meets, key=lambda k: F[k]) if meets else max(range(len(cand)), key=lambda k: t[k])
            p_tip, _ = self.probabilities(belief, *cand[best], F[best])
            if not meets or p_tip >= 1 - s.epsilon:
                break
            target[best] += s.kappa_step  # the normal approximation was short here: tighten and resolve
        solved = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        h, a = cand[best]
        force = float(F[best])
        if not meets:  # 1 - epsilon out of reach: the press with the least expected force
            best, force = self._best_effort(belief, cand, upper)
            h, a = cand[best]
        ms = 1e3 * (time.perf_counter() - t0)
        p_tip, p_fail = self.probabilities(belief, h, a, force)
        meets_target = solved and p_tip >= 1 - s.epsilon
        reasons = () if meets_target else self._why_not(belief, cand, upper)
        if not solved:
            reasons = (f"the solver stopped with {status}",) + reasons
        return PressPlan(solved and p_tip >= s.p_try_min, meets_target, best, h, a, force, p_tip, p_fail,
                         status, reasons, ms, resolves)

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
            need = pm.press_needed(b.m, b.x_c, b.mu_t, b.mu_f, h, a, s.pull_max_N, s.margins_N[:2], b.g)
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
            _, fail = self.probabilities(b, h, a, upper[k])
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


def paper_rule_forces(start_N: float = 5.0, factor: float = 1.25):
    """The paper's schedule: 5 N, then x1.25 after each attempt that slid or slipped."""
    F = start_N
    while True:
        yield F
        F *= factor


def kappa_for(epsilon: float) -> float:
    return float(norm.ppf(1 - epsilon / 3)) if 0 < epsilon < 1 else math.nan
