"""The retry schedule: after each press-and-pull attempt, condition the belief on what happened
(the mode that met the pull first and the force it took) and plan the next press - or stop,
saying why."""
from __future__ import annotations

from dataclasses import dataclass, field

from core.outcomes import Outcome
from planner.belief import RESULTS, Belief, after_attempt
from planner.press_planner import PressPlan, PressPlanner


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

    def next(self) -> PressPlan | Stop:
        """The next plan, or why there is none."""
        if self.history and self.history[-1][1] == Outcome.TIPPED:
            return Stop(Outcome.TIPPED)
        if len(self.history) >= self.max_attempts:
            return Stop(f"{self.max_attempts} attempts without tipping")
        plan = self.planner.plan(self.belief, self.candidates)
        if not plan.feasible:
            return Stop(f"no press within the limits tips the object with a chance of at least "
                        f"{self.planner.s.p_try_min:.0%} (best {plan.p_tip:.0%}) after {len(self.history)} attempts",
                        plan.reasons)
        return plan

    def record(self, plan: PressPlan, result: str, peak_N: float, seed: int = 0) -> None:
        """What the attempt with plan met first, at peak pull peak_N [N]."""
        if result not in RESULTS:
            raise ValueError(f"result must be one of {', '.join(RESULTS)}, not {result!r}")
        self.history.append((plan, result, peak_N))
        if result != Outcome.TIPPED:
            self.belief = after_attempt(self.belief, result, plan.press_N, peak_N, plan.h, plan.a, self.force_sd_N,
                                        seed=seed + len(self.history), psi=plan.pull_angle_rad,
                                        pull_max_N=self.planner.s.pull_max_N)
