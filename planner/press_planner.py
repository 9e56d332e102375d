"""The press planner: which press point, press force and pull direction make the object tip
before it slides and before the finger slips, with probability >= 1 - epsilon under the belief,
within the force, moment and pull limits (docs/design.md, "Press-and-pull feasibility";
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
from scipy.special import ndtri

from core.errors import FgtipError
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
    max_candidates: int = 10  # the problem's size: the nearest points (further ones add slide risk once a > mu_t h)
    # The pull's direction: horizontal along x_O - the admittance holds the vertical force at the
    # press (the servo regulates the force along z) and the arc's motion supplies the pull; a
    # controller that regulates its force along a tilted axis lets the pull tilt this far.
    pull_turn_deg: float = 0.0
    grid_points: int = 120  # presses evaluated exactly over the samples, per press point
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
        """(P(tips first within the pull limit), per condition P(violated)) over the samples,
        without the planning margins."""
        margins = (pm.slide_margin(b.m, b.x_c, b.mu_t, h, a, b.g, psi), pm.finger_margin(b.m, b.x_c, b.mu_f, h, a, b.g, psi),
                   pm.pull_margin(b.m, b.x_c, h, a, self.s.pull_max_N, b.g, psi))
        ok, fail = [], {}
        for name, (alpha, beta) in zip(CONDITIONS, margins):
            good = alpha + beta * F_p >= 0.0
            ok.append(good)
            fail[name] = float(b.weights @ ~good)
        return float(b.weights @ np.logical_and.reduce(ok)), fail

    def chance_curves(self, b: Belief, h: np.ndarray, a: np.ndarray, psi: np.ndarray,
                      grids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Over the samples, for each press point k (h, a, psi shape=(K,)) at each press in
        grids[k] (shape=(K, G)): the chance it tips first with the planning margins, and the
        mean press the samples it fails would need on a retry (their least press, or
        press_max_N where none works). Sorted cumulative sums over the samples' press intervals,
        not a samples x presses table. shape=(K, G) each."""
        s = self.s
        lo, hi = pm.press_interval(b.m[None, :], b.x_c[None, :], b.mu_t[None, :], b.mu_f[None, :], h[:, None],
                                   a[:, None], s.pull_max_N, s.margins_N, b.g, psi[:, None])
        none = lo > hi
        lo, hi = np.where(none, np.inf, lo), np.where(none, np.inf, hi)  # never started, never ended
        w = np.broadcast_to(b.weights, lo.shape)
        retry = np.where(none, s.press_max_N, np.clip(lo, s.press_min_N, s.press_max_N))
        by_lo, by_hi = np.argsort(lo, axis=1), np.argsort(hi, axis=1)
        lo_s, hi_s = np.take_along_axis(lo, by_lo, 1), np.take_along_axis(hi, by_hi, 1)
        zero = np.zeros((len(h), 1))
        cw_lo = np.hstack([zero, np.cumsum(np.take_along_axis(w, by_lo, 1), axis=1)])
        cw_hi = np.hstack([zero, np.cumsum(np.take_along_axis(w, by_hi, 1), axis=1)])
        cr_lo = np.hstack([zero, np.cumsum(np.take_along_axis(w * retry, by_lo, 1), axis=1)])
        cr_hi = np.hstack([zero, np.cumsum(np.take_along_axis(w * retry, by_hi, 1), axis=1)])
        P, next_force = np.zeros(grids.shape), np.zeros(grids.shape)
        for k in range(len(h)):
            i_lo = np.searchsorted(lo_s[k], grids[k], side="right")  # lo <= F
            i_hi = np.searchsorted(hi_s[k], grids[k], side="left")  # hi < F
            P[k] = cw_lo[k, i_lo] - cw_hi[k, i_hi]
            # failing: lo > F, hi < F, or no press at all (retry at the limit)
            retry_sum = (cr_lo[k, -1] - cr_lo[k, i_lo]) + cr_hi[k, i_hi] + float(w[k] @ none[k]) * s.press_max_N
            next_force[k] = retry_sum / np.maximum(1.0 - P[k], 1e-12)
        return P, next_force

    # ---- solve and check ----------------------------------------------------------------------
    def plan(self, belief: Belief, candidates: list[tuple[float, float]]) -> PressPlan:
        """candidates: (h, a) [m] of the press points perception offers; the max_candidates
        nearest the edge are planned over. The plan's candidate indexes the list given."""
        t0 = time.perf_counter()
        s, K = self.s, self._K
        order = _checked(belief, candidates, s)[:K]
        if not order:
            return PressPlan(False, False, None, None, None, None, 0.0, 0.0, {}, "not solved",
                             ("no press candidates: the top face is not level or too small for the fingertip",))
        cand = [tuple(float(v) for v in candidates[i]) for i in order]
        n = len(cand)
        hs, as_ = np.full(K, cand[0][0]), np.full(K, cand[0][1])
        hs[:n], as_[:n] = zip(*cand)  # padding rows repeat the nearest candidate
        upper = np.minimum(s.press_max_N, s.moment_max_Nm / np.maximum(as_, 1e-9))
        # 1. the second-moment problem: a pull angle and a press per point, and the kappa reached
        phi = self.phi(belief)
        mean_phi = belief.weights @ phi
        d = phi - mean_phi
        cov_phi = (d * belief.weights[:, None]).T @ d
        p = np.r_[hs, as_, mean_phi, cov_phi.T.ravel(), s.margins_N]
        target = np.full(K, kappa_for(s.epsilon))
        turn = math.radians(s.pull_turn_deg)
        top = np.maximum(upper, s.press_min_N)
        r = self._solver(x0=np.r_[top, np.zeros(K), np.zeros(K)], p=p,
                         lbx=np.r_[np.full(K, s.press_min_N), np.full(K, -turn), np.full(K, -50.0)],
                         ubx=np.r_[top, np.full(K, turn), target],
                         lbg=np.r_[np.zeros(3 * K), np.full(K, -np.inf)], ubg=np.r_[np.full(3 * K, np.inf), top])
        status = self._solver.stats()["return_status"]
        solved = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        x = np.asarray(r["x"]).ravel()
        F_bound, psi, t = x[:K], (x[K:2 * K] if solved else np.zeros(K)), x[2 * K:]
        # 2. the check: every point at that angle, exactly over the samples; the least load
        # that tips with 1 - epsilon within the limits
        curves, best, force, least = [None] * n, None, math.nan, math.inf
        live = [k for k in range(n) if upper[k] >= s.press_min_N]  # else no press the admittance holds
        if live:
            grids = np.array([np.linspace(s.press_min_N, upper[k], s.grid_points) for k in live])
            P_all, next_all = self.chance_curves(belief, hs[live], as_[live], psi[live], grids)
            for row, k in enumerate(live):
                grid, P = grids[row], P_all[row]
                load = grid if psi[k] == 0 else grid - math.sin(psi[k]) * pm.tip_force(
                    belief.weights @ belief.m, belief.weights @ belief.x_c, hs[k], as_[k], grid, belief.g, psi[k])
                curves[k] = (grid, P, next_all[row], load)
                meets = (P >= 1 - s.epsilon) & (load <= upper[k])
                if meets.any():
                    i = int(np.argmax(meets))
                    if load[i] < least:
                        best, force, least = k, float(grid[i]), float(load[i])
        meets_target = best is not None
        if not meets_target:  # 1 - epsilon out of reach: the press with the least expected force
            best, force = self._best_effort(belief, curves)
        h, a = cand[best]
        angle = float(psi[best])
        p_tip, p_fail = self.probabilities(belief, h, a, force, angle) if math.isfinite(force) else (0.0, {})
        reasons = () if meets_target else self._why_not(belief, cand, psi, curves)
        if not solved:
            reasons = (f"the second-moment problem stopped with {status}",) + reasons
        ms = 1e3 * (time.perf_counter() - t0)
        return PressPlan(bool(math.isfinite(force) and p_tip >= s.p_try_min), meets_target, order[best], h, a,
                         force if math.isfinite(force) else None, angle, p_tip, p_fail, status, reasons, ms,
                         float(F_bound[best]) if solved and t[best] >= target[best] - 1e-6 else None)

    def _best_effort(self, b: Belief, curves: list) -> tuple[int, float]:
        """Where no press tips with 1 - epsilon (a broad belief before Mode 2: Mode 1 measures
        mu_t m, not m): among the points reaching the best chance, the press whose attempt costs
        the least force in expectation - its own, and if it fails one more attempt at what the
        samples it failed need, plus attempt_cost_N - with a chance of at least best_effort_p
        (or what the point reaches). A failure measures the failing mode (a slide:
        mu_t (m g + F_p); a slip: mu_f F_p), so the next plan is sharper. (candidate, press [N];
        nan when no point has a press)."""
        s = self.s
        reach = [float(c[1].max()) if c is not None else -1.0 for c in curves]
        best, best_cost, force = int(np.argmax(reach)), math.inf, math.nan
        for k, c in enumerate(curves):
            if c is None or reach[k] < max(reach) - 0.01:
                continue
            grid, P, next_force, load = c
            cost = load + (1 - P) * (s.attempt_cost_N + next_force)
            allowed = P >= min(s.best_effort_p, reach[k] - 0.02)
            i = int(np.argmin(np.where(allowed, cost, np.inf)))
            if cost[i] < best_cost:
                best, best_cost, force = k, float(cost[i]), float(grid[i])
        return best, force

    def _why_not(self, b: Belief, cand: list, psi: np.ndarray, curves: list) -> tuple[str, ...]:
        """At each point's best press, which condition fails most often, and what would help."""
        worst = {}
        for k, c in enumerate(curves):
            if c is None:
                worst.setdefault("moment_bound", []).append(1.0)
                continue
            F = float(c[0][int(np.argmax(c[1]))])
            _, fail = self.probabilities(b, *cand[k], F, psi[k])
            name = max(fail, key=fail.get)
            worst.setdefault(name, []).append(fail[name])
        s = self.s
        help_ = {
            "table_slide": "the table slides before the object tips: press nearer the edge (a < mu_t h) or on a higher "
                           "face, tip over another edge (a smaller x_c), or accept Mode 1's mu_t m alone",
            "finger_slip": "the finger slips before the object tips: it needs F_p >= m g x_c / (mu_f h - a) (a "
                           f"horizontal pull) beyond F_max {s.press_max_N:.0f} N or the moment bound; a grippier "
                           "fingertip, a higher press point, or larger limits",
            "pull_limit": f"tipping needs a pull above the {s.pull_max_N:.0f} N the arm and sensor allow: a higher "
                          "press point or another edge",
            "moment_bound": f"the moment bound {s.moment_max_Nm:.2f} N m leaves less than the least press "
                            f"({s.press_min_N:.1f} N) this far from the edge: a point nearer the edge"}
        return tuple(f"{name}: violated with probability up to {max(ps):.0%} at {len(ps)} of {len(curves)} press points "
                     f"at their best press; " + help_[name]
                     for name, ps in sorted(worst.items(), key=lambda kv: -max(kv[1])))


class PlanError(FgtipError):
    """Planner input that cannot be planned on: which, and why."""


def _checked(b: Belief, candidates, s: PlannerSettings) -> list[int]:
    """Indices of the candidates by distance from the edge; PlanError on bad input."""
    if not 0 < s.epsilon < 1:
        raise PlanError(f"epsilon must lie in (0, 1), not {s.epsilon}")
    if len(b.weights) == 0 or not np.isfinite(b.samples).all() or not np.isfinite(b.weights).all() \
            or (b.weights < 0).any() or abs(float(b.weights.sum()) - 1.0) > 1e-6:
        raise PlanError("the belief needs finite samples and non-negative weights that sum to 1")
    for i, c in enumerate(candidates):
        if len(c) != 2 or not all(math.isfinite(float(v)) for v in c) or c[0] <= 0 or c[1] < 0:
            raise PlanError(f"press candidate {i}: (h, a) must be finite with h > 0 and a >= 0, not {tuple(c)}")
    return sorted(range(len(candidates)), key=lambda i: candidates[i][1])


def paper_rule_forces(start_N: float = 5.0, factor: float = 1.25):
    """The paper's schedule: 5 N, then x1.25 after each attempt that slid or slipped."""
    F = start_N
    while True:
        yield F
        F *= factor


def kappa_for(epsilon: float) -> float:
    return float(ndtri(1 - epsilon / 3)) if 0 < epsilon < 1 else math.nan
