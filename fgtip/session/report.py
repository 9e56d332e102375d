"""The session's report.json: the offline estimate of the trial directory it wrote (so that
`python -m fgtip.estimate DIR` reproduces it) plus what only the session knows - its status and
exit code, the attempts that did not tip, Mode 1's outcome, the phases' wall times - and, in the
sim, the truth for comparison."""
from __future__ import annotations

import dataclasses
import math

from core.outcomes import EdgeStatus, SessionStatus
from core.trial.reader import read_trial_set
from core.trial.records import TrialSet
from fgtip import __version__
from fgtip.estimator import Result, estimate
from fgtip.report import build_report
from fgtip.session.runner import SessionRecord, SessionSettings

EXIT_OK, EXIT_BAD_INPUT, EXIT_LIMITED, EXIT_FAILED = 0, 2, 3, 4


def status_of(rec: SessionRecord, res: Result | None) -> tuple[str, int, list[str]]:
    """(status, exit code, why) - complete; limited (the report says which estimates are bounds
    or missing); failed (a fault: partial data kept); interrupted (SIGINT or SIGTERM: partial data
    kept, exit 128 + the signal's number)."""
    why = []
    if rec.interrupted is not None:
        return (SessionStatus.INTERRUPTED, rec.interrupted.exit_code,
                [f"{rec.interrupted} during {rec.stopped_in}" + (f"; the arm {rec.retreat}" if rec.retreat else "")])
    if rec.fault:
        return SessionStatus.FAILED, EXIT_FAILED, [rec.fault]
    if rec.push is not None and rec.push.slip is None:
        why.append(f"Mode 1 did not slide the object: {rec.push.detail}; mu_t is a lower bound or missing")
    tipped = [e for e in rec.edges if e.status == EdgeStatus.TIPPED]
    if not tipped:
        why.append("no press-and-pull tipped the object within the limits: only Mode 1's product "
                   "mu_t (m g + f_down) is measured" + (f" ({rec.edges[-1].reason})" if rec.edges else ""))
    elif len(tipped) < len(rec.edges):
        why += [f"trial {e.trial_index:02d} ({e.edge} edge) {e.status}: {e.reason}"
                for e in rec.edges if e.status != EdgeStatus.TIPPED]
    if res is not None and res.fused is not None and not res.fused.identified:
        why.append("m is not identified")
    return (SessionStatus.LIMITED, EXIT_LIMITED, why) if why else (SessionStatus.COMPLETE, EXIT_OK, why)


def mu_t_lower_bound(rec: SessionRecord, rep: dict, g: float) -> dict | None:
    """A push that stopped without a slip bounds mu_t below: mu_t > F_peak / (m g + f_down), taken
    at m's upper 95 % bound when m is estimated (the bound then holds with 97.5 %)."""
    if rec.push is None or rec.push.result != "stop_force":
        return None
    m = rep["estimates"]["m"]
    if m.get("mean") is None:
        return {"mu_t_m_g_N": rec.push.peak_N, "note": "m unknown: mu_t m g exceeds this push force"}
    m_hi, f_down = m["ci95"][1], rec.push.f_down_at_peak_N
    return {"mu_t": rec.push.peak_N / (m_hi * g + f_down), "push_peak_N": rec.push.peak_N, "f_down_N": f_down,
            "note": "mu_t exceeds this: the push stopped at its force limit without a slip; mu_t > F / (m g + f_down) "
                    "with m at its upper 95 % bound"}


def session_report(rec: SessionRecord, path: str, driver: str, s: SessionSettings, wall_s: float,
                   extra: dict | None = None) -> tuple[dict, Result | None, TrialSet | None]:
    ts = res = None
    try:
        ts = read_trial_set(path)
    except Exception as e:  # nothing recorded yet (a fault before the push): the report says so
        rep = {"schema": "fgtip.report/1", "object": rec.meta.object if rec.meta else None, "driver": driver,
               "fgtip_version": __version__, "settings": dataclasses.asdict(s.estimator),
               "estimates": {k: {"mean": None, "sd": None, "ci95": None, "unit": ""}
                             for k in ("m", "z_c", "x_c", "mu_t", "theta_star")},
               "covariance": None, "x_c_source": None, "trials": [], "ground_truth": rec.meta.ground_truth if rec.meta else None,
               "warnings": [f"no data to estimate from: {e}"]}
        if not rec.fault and (rec.edges or rec.push):  # recorded, yet unreadable: not a complete session
            rec.fault = f"the recorded data cannot be estimated from: {e}"
    else:
        res = estimate(ts, s.estimator)
        rep = build_report(res, ts, driver=driver)
    recorded = {t["index"] for t in rep["trials"]}
    for e in rec.edges:
        entry = next((t for t in rep["trials"] if t["index"] == e.trial_index), None)
        if entry is None:
            rep["trials"].append({"index": e.trial_index, "status": e.status, "edge": e.edge, "group": e.group,
                                  "reason": e.reason, "estimates": None, "press_attempts": e.attempts,
                                  "max_tilt_rad": None, "duration_s": None})
        else:
            entry["group"] = e.group
        (entry or rep["trials"][-1])["limit_violations"] = e.limit_violations
        if e.yaw_drift_deg is not None:
            (entry or rep["trials"][-1])["yaw_drift_deg"] = e.yaw_drift_deg
    rep["trials"].sort(key=lambda t: t["index"])
    rep.setdefault("warnings", []).extend(pivot_warnings(rec))
    status, code, why = status_of(rec, res)
    bound = mu_t_lower_bound(rec, rep, rec.meta.gravity if rec.meta else 9.81)
    if bound:
        rep["mu_t_lower_bound"] = bound
    phases: dict[str, float] = {}
    clocks: dict[str, dict[str, float]] = {}
    for name, _, dt, advanced in rec.phases:
        phases[name] = phases.get(name, 0.0) + dt
        for k, v in advanced.items():
            clocks.setdefault(name, {}).setdefault(k, 0.0)
            clocks[name][k] += v
    groups = sorted({e.group for e in rec.edges})
    rep["session"] = {
        "status": status, "exit_code": code, "why": why,
        "trials_requested": s.trials,
        "trials_complete": sum(all(e.status == EdgeStatus.TIPPED for e in rec.edges if e.group == g) for g in groups),
        "pivots": rec.pivots, "pivots_reason": rec.pivots_reason,
        "mode1": None if rec.push is None else {"result": rec.push.result, "face": rec.push_face, "peak_N": rec.push.peak_N,
                                                "detail": rec.push.detail},
        "unrecorded_trials": sorted({e.trial_index for e in rec.edges} - recorded),
        "wall_s": wall_s, "phases_wall_s": phases, "seed": s.seed, "policy": s.policy,
    }
    if clocks:  # the rig's own clocks per phase (the sim: sim time, physics wall time)
        rep["session"]["phases_clocks"] = clocks
    if extra:
        rep["session"].update(extra)
    if res is not None and res.fused is not None and rep.get("ground_truth"):
        rep["errors"] = relative_errors(rep)
    return rep, res, ts


# the median of a tip's looks: a single look's pivot strays up to 1.4 mm in the perception bench,
# the policy sweep's medians stayed under 0.5 mm in 96 of 108 complete cases
PIVOT_MOVED_M = 0.001


def pivot_warnings(rec: SessionRecord, moved_m: float = PIVOT_MOVED_M) -> list[str]:
    """Per tipped edge, a warning where vision's looks during the tip (after the first, which may
    come before the object has left the table) put the pivot further than moved_m from where it
    stood before the attempt, by their median: the estimate's pivot is the centre of the finger's
    arc (vision's pivot its prior), which a sliding pivot leaves, so m and the CoM are off by about
    that shift over the CoM's lever (the sim's contact solve let a heavily pressed edge slide so:
    docs/decisions/press-from-below.md, "The ε = 0.05 planner's table")."""
    out = []
    for e in rec.edges:
        if e.status != EdgeStatus.TIPPED or not e.attempts:
            continue
        shifts = [lk["pivot_shift_mm"] for lk in (e.attempts[-1].get("looks") or [])[1:] if lk.get("pivot_shift_mm") is not None]
        if shifts:
            mid = sorted(shifts)[len(shifts) // 2]
            if abs(mid) > 1e3 * moved_m:
                out.append(f"trial {e.trial_index:02d}: vision saw the pivot move {mid:+.1f} mm along x_O while it tipped "
                           f"(median of {len(shifts)} looks); the estimate's pivot is the finger arc's centre, so m and the "
                           "CoM carry about that shift over the CoM's lever")
    return out


def relative_errors(rep: dict) -> dict:
    """(estimate - truth) / truth and whether the 95 % interval holds the truth, per parameter."""
    gt, out = rep["ground_truth"], {}
    for k, e in rep["estimates"].items():
        t = gt.get(k)
        if e.get("mean") is None or not isinstance(t, (int, float)) or t == 0:
            continue
        lo, hi = e["ci95"]
        out[k] = {"rel": (e["mean"] - t) / t, "in_ci95": bool(lo <= t <= hi),
                  "z": (e["mean"] - t) / e["sd"] if e["sd"] else math.inf}
    return out
