"""Planner benchmark: sampled objects, the belief a session has after Mode 1, and the analytic
outcome model - the planner's retry schedule against the paper's rule (5 N, x1.25, pressed at
the first candidate) in the same run."""
from __future__ import annotations

import math
import statistics

import numpy as np

from planner import press_model as pm
from planner.belief import after_push
from planner.press_planner import PlannerSettings, PressPlanner, paper_rule_forces
from planner.retry import RetrySchedule, Stop

DENSITY_PRIOR = (50.0, 5000.0)  # [kg/m^3] what the session assumes from vision's volume
FORCE_SD_N = 0.05  # peak pull force noise of an attempt
SLIP_SD = 0.02  # relative SD of Mode 1's slip force


def sample_objects(n: int, seed: int = 0) -> list[dict]:
    """Objects in the issue's ranges: m 0.1-6 kg, mu_t 0.1-0.8, x_c 0.02-0.12 m, h 0.1-0.55 m,
    mu_f 0.4-1.2; a square footprint W with x_c in its middle 40 %; density 100-3000 kg/m^3."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x_c = rng.uniform(0.02, 0.12)
        W = x_c / rng.uniform(0.3, 0.7)
        h = rng.uniform(0.10, 0.55)
        rho = math.exp(rng.uniform(math.log(100), math.log(3000)))
        m = rho * W * W * h
        if not 0.1 <= m <= 6.0:
            continue
        out.append({"m": m, "mu_t": rng.uniform(0.1, 0.8), "x_c": x_c, "h": h, "mu_f": rng.uniform(0.4, 1.2), "W": W})
    return out


def candidates(o: dict, first_m: float = 0.014, spacing_m: float = 0.005, n: int = 16) -> list[tuple[float, float]]:
    """Press points on the top as perception spaces them: from a fingertip and an inset in."""
    a = first_m + spacing_m * np.arange(n)
    return [(o["h"], float(x)) for x in a[a <= o["W"] - first_m]]


def session_belief(o: dict, seed: int):
    """What the session knows after Mode 1: the slip force (2 % noise), the x_c prior from the
    footprint (centroid, W / sqrt 12), m from vision's volume x DENSITY_PRIOR."""
    rng = np.random.default_rng(seed)
    slip = o["mu_t"] * o["m"] * pm.G * (1 + SLIP_SD * rng.standard_normal())
    V = o["W"] ** 2 * o["h"]
    return after_push(slip, SLIP_SD * slip, (o["W"] / 2, o["W"] / math.sqrt(12)),
                      (DENSITY_PRIOR[0] * V, DENSITY_PRIOR[1] * V), seed=seed, mu_f_range=(0.3, 1.3))


def _attempt(o, h, a, F, rng, psi=0.0, pull_max=math.inf):
    result, peak = pm.outcome(o["m"], o["x_c"], o["mu_t"], o["mu_f"], h, a, F, psi=psi, pull_max=pull_max)
    return result, peak + FORCE_SD_N * rng.standard_normal()


def run_planner(o: dict, planner: PressPlanner, seed: int) -> dict:
    rng = np.random.default_rng(seed + 1)
    sched = RetrySchedule(planner, session_belief(o, seed), candidates(o), force_sd_N=FORCE_SD_N)
    forces, solve_ms, plans = [], [], []
    while True:
        step = sched.next()
        if isinstance(step, Stop):
            break
        solve_ms.append(step.solve_ms)
        result, peak = _attempt(o, step.h, step.a, step.press_N, rng, step.pull_angle_rad, planner.s.pull_max_N)
        forces.append(step.press_N)
        plans.append({"meets_target": step.meets_target, "p_tip": step.p_tip, "result": result})
        sched.record(step, result, peak, seed=seed)
    return {"attempts": len(forces), "tipped": step.reason == "tipped", "forces": forces, "solve_ms": solve_ms,
            "plans": plans, "stop": step.reason, "reasons": list(step.reasons)}


def run_paper_rule(o: dict, F_max: float, seed: int, max_attempts: int = 20, pull_max: float = math.inf) -> dict:
    rng = np.random.default_rng(seed + 1)
    h, a = candidates(o)[0]
    forces = []
    for F in paper_rule_forces():
        forces.append(F)
        result, _ = _attempt(o, h, a, F, rng, 0.0, pull_max)
        if result == "tipped" or len(forces) >= max_attempts:
            break
    return {"attempts": len(forces), "tipped": result == "tipped", "forces": forces,
            "violations": sum(f > F_max for f in forces)}


def run(n: int = 200, seed: int = 0) -> dict:
    settings = PlannerSettings()
    planner = PressPlanner(settings)
    rows = []
    for i, o in enumerate(sample_objects(n, seed)):
        # tippable: some press point has a press the admittance holds within F_max, the moment
        # bound and the pull limit that tips it first
        tippable = any(
            max(settings.press_min_N, pm.min_press_to_tip(o["m"], o["x_c"], o["mu_t"], o["mu_f"], h, a,
                                                          pull_max=settings.pull_max_N))
            <= min(settings.press_max_N, settings.moment_max_Nm / a) and
            pm.outcome(o["m"], o["x_c"], o["mu_t"], o["mu_f"], h, a,
                       max(settings.press_min_N, pm.min_press_to_tip(o["m"], o["x_c"], o["mu_t"], o["mu_f"], h, a,
                                                                     pull_max=settings.pull_max_N)) + 1e-6,
                       pull_max=settings.pull_max_N)[0] == "tipped"
            for h, a in candidates(o))
        rows.append({"object": o, "tippable": tippable, "planner": run_planner(o, planner, seed + 17 * i),
                     "paper": run_paper_rule(o, settings.press_max_N, seed + 17 * i, pull_max=settings.pull_max_N)})
    ok = [r for r in rows if r["tippable"]]

    def mean(key, method, rs):
        return statistics.fmean(r[method][key] for r in rs) if rs else math.nan
    return {
        "n_objects": len(rows), "tippable": len(ok),
        "planner_mean_total_force_N": statistics.fmean(sum(r["planner"]["forces"]) for r in ok),
        "paper_rule_mean_total_force_N": statistics.fmean(sum(r["paper"]["forces"]) for r in ok),
        "planner_mean_attempts": mean("attempts", "planner", ok),
        "planner_mean_attempts_all": mean("attempts", "planner", rows),
        "paper_rule_mean_attempts_all": mean("attempts", "paper", rows),
        "paper_rule_mean_attempts": mean("attempts", "paper", ok),
        "planner_tipped": sum(r["planner"]["tipped"] for r in ok), "paper_rule_tipped": sum(r["paper"]["tipped"] for r in ok),
        "planner_mean_force_N": statistics.fmean(f for r in ok for f in r["planner"]["forces"]),
        "paper_rule_mean_force_N": statistics.fmean(f for r in ok for f in r["paper"]["forces"]),
        "planner_max_force_N": max(f for r in rows for f in r["planner"]["forces"] or [0.0]),
        "paper_rule_max_force_N": max(f for r in rows for f in r["paper"]["forces"]),
        "force_limit_violations": sum(f > settings.press_max_N + 1e-9 for r in rows for f in r["planner"]["forces"]),
        "paper_rule_force_limit_violations": sum(r["paper"]["violations"] for r in rows),
        "untippable_stopped_with_reason": sum(not r["planner"]["tipped"] and bool(r["planner"]["reasons"])
                                              for r in rows if not r["tippable"]),
        "untippable": len(rows) - len(ok),
        "solve_ms_median": statistics.median(t for r in rows for t in r["planner"]["solve_ms"]),
        "calibration": _calibration([p for r in rows for p in r["planner"]["plans"]]),
        "F_max_N": settings.press_max_N, "epsilon": settings.epsilon, "objects": rows}


def _calibration(plans: list[dict]) -> dict:
    """Plans that met 1 - epsilon and how many tipped; best efforts: the chance they claimed
    against how many tipped."""
    met = [p for p in plans if p["meets_target"]]
    best = [p for p in plans if not p["meets_target"]]
    return {"met_target": len(met), "met_target_tipped": sum(p["result"] == "tipped" for p in met),
            "best_effort": len(best), "best_effort_claimed": statistics.fmean(p["p_tip"] for p in best) if best else None,
            "best_effort_tipped": statistics.fmean(p["result"] == "tipped" for p in best) if best else None}


def report(r: dict) -> str:
    return "\n".join([
        f"press planning on {r['n_objects']} sampled objects ({r['tippable']} tippable within F_max {r['F_max_N']:.0f} N), "
        f"analytic outcome model, epsilon {r['epsilon']}",
        f"{'':<22} {'planner':>10} {'paper rule':>11}",
        f"{'mean attempts':<22} {r['planner_mean_attempts']:>10.2f} {r['paper_rule_mean_attempts']:>11.2f}",
        f"{'  (all objects)':<22} {r['planner_mean_attempts_all']:>10.2f} {r['paper_rule_mean_attempts_all']:>11.2f}",
        f"{'tipped':<22} {r['planner_tipped']:>10d} {r['paper_rule_tipped']:>11d}",
        f"{'mean press [N]':<22} {r['planner_mean_force_N']:>10.1f} {r['paper_rule_mean_force_N']:>11.1f}",
        f"{'max press force [N]':<22} {r['planner_max_force_N']:>10.1f} {r['paper_rule_max_force_N']:>11.1f}",
        f"{'press per object [N]':<22} {r['planner_mean_total_force_N']:>10.1f} {r['paper_rule_mean_total_force_N']:>11.1f}",
        f"{'forces above F_max':<22} {r['force_limit_violations']:>10d} {r['paper_rule_force_limit_violations']:>11d}",
        f"untippable objects stopped with a reason: {r['untippable_stopped_with_reason']} of {r['untippable']}",
        f"plans meeting 1 - epsilon: {r['calibration']['met_target']}, of them tipped {r['calibration']['met_target_tipped']}; "
        f"best efforts: {r['calibration']['best_effort']}, claimed {r['calibration']['best_effort_claimed']:.2f}, "
        f"tipped {r['calibration']['best_effort_tipped']:.2f}",
        f"solve time per plan: {r['solve_ms_median']:.1f} ms median (limit 20 ms)"])
