"""The retry schedule: after each press-and-pull attempt, condition the belief on what happened
(the mode that met the pull first and the force it took) and plan the next press - or stop,
saying why."""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

from core.outcomes import Outcome
from planner.belief import RESULTS, Belief, after_attempt
from planner.press_planner import PressPlan, PressPlanner, paper_rule_forces


@dataclass(frozen=True)
class Stop:
    reason: str
    reasons: tuple[str, ...] = ()  # the planner's, when no press can work


@dataclass
class RetrySchedule:
    """planner: built once; belief: after Mode 1; candidates: (h, a) [m] from perception.
    force_sd_N: how well the peak pull force of an attempt is measured."""

    planner: PressPlanner
    belief: Belief
    candidates: list[tuple[float, float]]
    force_sd_N: float = 0.1
    max_attempts: int = 6
    history: list = field(default_factory=list)  # (plan, result, peak_N)
    violations: int = 0  # presses asked for beyond the force limits (none from the planner: its problem holds them)
    stale: str = ""  # why the belief is the one before the last attempt: no sample of it explained that attempt

    def _ended(self) -> Stop | None:
        if self.history and self.history[-1][1] == Outcome.TIPPED:
            return Stop(Outcome.TIPPED)
        if len(self.history) >= self.max_attempts:
            return Stop(f"{self.max_attempts} attempts without tipping")
        return None

    def next(self) -> PressPlan | Stop:
        """The next plan, or why there is none (also where the belief could not explain the last
        attempt: what the planner would plan on is what the object has just contradicted)."""
        if (ended := self._ended()) is not None:
            return ended
        if self.stale:
            return Stop(f"the planner's belief cannot explain attempt {len(self.history)}: {self.stale}; the object does "
                        "not behave as its model of the press says (a contact the model does not have)")
        plan = self.planner.plan(self.belief, self.candidates)
        if not plan.feasible:
            return Stop(f"no press within the limits tips the object with a chance of at least "
                        f"{self.planner.s.p_try_min:.0%} (best {plan.p_tip:.0%}) after {len(self.history)} attempts",
                        plan.reasons)
        return plan

    def record(self, plan: PressPlan, result: str, peak_N: float, seed: int = 0) -> None:
        """What the attempt with plan met first, at peak pull peak_N [N]. An attempt no sample of
        the belief explains keeps the belief it had and says why in `stale`."""
        if result not in RESULTS:
            raise ValueError(f"result must be one of {', '.join(RESULTS)}, not {result!r}")
        self.history.append((plan, result, peak_N))
        if result != Outcome.TIPPED:
            try:
                self.belief = after_attempt(self.belief, result, plan.press_N, peak_N, plan.h, plan.a, self.force_sd_N,
                                            seed=seed + len(self.history), psi=plan.pull_angle_rad,
                                            pull_max_N=self.planner.s.pull_max_N)
                self.stale = ""
            except ValueError as e:  # the result is valid (checked above): no sample explains it
                self.stale = str(e)


@dataclass
class PaperRuleSchedule(RetrySchedule):
    """The paper's rule as a schedule: press start_N at the press point nearest the edge, times
    factor after every attempt that did not tip, the pull horizontal. It does not plan: the
    belief is conditioned as the planner's is (a push over the far edge after it uses it), but
    the press does not depend on it. The session's limits hold: a press the rule asks for beyond
    F_max or the top face's moment bound is not made - the edge stops, and the press is counted
    in `violations` (what the rule, run unbounded, would have exceeded)."""

    max_attempts: int = 20  # the rule's own stop is the force limit (5 N x 1.25^8 = 29.8 N under F_max 30 N)
    start_N: float = 5.0
    factor: float = 1.25

    def next(self) -> PressPlan | Stop:
        if (ended := self._ended()) is not None:
            return ended
        if not self.candidates:
            return Stop("no press candidates")
        h, a = self.candidates[0]
        F = next(itertools.islice(paper_rule_forces(self.start_N, self.factor), len(self.history), None))
        s = self.planner.s
        limit = min(s.press_max_N, s.moment_max_Nm / a) if a > 0 else s.press_max_N
        if F > limit:
            self.violations += 1
            return Stop(f"the paper's rule asks for {F:.1f} N after {len(self.history)} attempts, beyond the limit "
                        f"{limit:.1f} N (F_max {s.press_max_N:g} N, moment {s.moment_max_Nm:g} N m at a = {1e3 * a:.0f} mm)")
        return PressPlan(feasible=True, meets_target=False, candidate=0, h=h, a=a, press_N=F, pull_angle_rad=0.0,
                         p_tip=math.nan, p_fail={}, solver_status="paper rule")
