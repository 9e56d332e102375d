"""Session benchmark: the whole estimation in the sim cell, noise on, defaults - the paper's four
objects at their default poses (and, with poses="random", at a seeded random yaw within +-30 deg
and position in reach), N trials each in one session: trials complete, the fused estimate's
error against the truth next to the paper's Table 2, the share of (object, parameter, trial)
whose 95 % interval holds the truth, the flashlight's yaw drift, the wall time per trial and the
sim's real-time factor. Sessions run in parallel processes, one per core."""
from __future__ import annotations

import math
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from fgtip.paper import TABLE2

OBJECTS = ("box", "heart", "flashlight", "monitor")
DEFAULT_POSES = {"box": (0.45, 0.0, 0.0), "heart": (0.45, 0.0, 0.0), "flashlight": (0.45, 0.0, 0.0),
                 "monitor": (0.50, 0.0, 0.0)}
PARAMS = ("m", "z_c", "mu_t")


def random_pose(name: str, seed: int) -> tuple[float, float, float]:
    """Yaw within +-30 deg; x, y where both cameras see the object whole and the arm reaches it
    (the monitor: x 0.48-0.53 m, y +-0.03 m; the others x 0.42-0.48, y +-0.05)."""
    rng = np.random.default_rng(1000 + seed)
    yaw = math.radians(rng.uniform(-30, 30))
    if name == "monitor":
        return float(rng.uniform(0.48, 0.53)), float(rng.uniform(-0.03, 0.03)), yaw
    return float(rng.uniform(0.42, 0.48)), float(rng.uniform(-0.05, 0.05)), yaw


def run_one(name: str, pose: tuple[float, float, float], trials: int, seed: int, out: str) -> dict:
    from fgtip.session.execute import execute
    from fgtip.session.runner import SessionSettings
    from fgtip.session.sim_rig import SimRig
    from fgtip.session.trial_dir import SessionDirectory
    t0 = time.perf_counter()
    rig = SimRig(name, pose, seed=seed)
    try:
        setup = {"wall_s": time.perf_counter() - t0, **rig.clocks()}  # the world, the tool's identification
        rep, rec = execute(rig, SessionDirectory(out), SessionSettings(trials=trials, seed=seed), record=False)
        total_physics_s = rig.clocks()["physics_wall_s"]
    finally:
        rig.close()
    wall = time.perf_counter() - t0
    gt = rep["ground_truth"]
    row = {"object": name, "pose": list(pose), "dir": out, "status": rep["session"]["status"],
           "trials": trials, "trials_complete": rep["session"]["trials_complete"],
           "pivots": rep["session"]["pivots"], "x_c_source": rep["x_c_source"], "wall_s": wall,
           "sim_time_s": rep["session"].get("sim_time_s"), "yaw_drift_deg": rep["session"].get("yaw_drift_deg"),
           "max_trial_yaw_drift_deg": max((abs(e.yaw_drift_deg) for e in rec.edges if e.yaw_drift_deg is not None), default=None),
           "attempts": sum(len(e.attempts) for e in rec.edges), "edges": len(rec.edges), "fused": {}, "per_trial": [],
           "physics_wall_s": total_physics_s, "phases": _phases(setup, rep["session"], wall)}
    for k in PARAMS:
        e = rep["estimates"][k]
        row["fused"][k] = None if e["mean"] is None else {
            "mean": e["mean"], "sd": e["sd"], "truth": gt[k], "rel_err": (e["mean"] - gt[k]) / gt[k],
            "in_ci95": e["ci95"][0] <= gt[k] <= e["ci95"][1]}
    seen = set()
    for t in rep["trials"]:
        if t.get("group") in seen or not t.get("estimates"):
            continue
        seen.add(t.get("group"))
        est = t["estimates"]
        row["per_trial"].append({k: (None if est[k]["mean"] is None else
                                     bool(est[k]["ci95"][0] <= gt[k] <= est[k]["ci95"][1])) for k in PARAMS})
    return row


def _phases(setup: dict, session: dict, wall_s: float) -> dict:
    """Wall, sim and physics-wall seconds per phase of one run: the rig's set-up (world, tool
    identification), the session's phases, and the rest (estimate, report, writing, closing)."""
    out = {"setup": {"wall_s": setup["wall_s"], "sim_s": setup["sim_s"], "physics_wall_s": setup["physics_wall_s"]}}
    clocks = session.get("phases_clocks", {})
    for name, w in session["phases_wall_s"].items():
        out[name] = {"wall_s": w, **clocks.get(name, {})}
    rest = wall_s - sum(p["wall_s"] for p in out.values())
    out["estimate, report"] = {"wall_s": rest, "sim_s": 0.0, "physics_wall_s": 0.0}
    return out


def run(trials: int = 10, seed: int = 0, poses: str = "default", objects=OBJECTS, out: str | None = None,
        workers: int | None = None) -> dict:
    out = out or tempfile.mkdtemp(prefix="fgtip-bench-session-")
    jobs = []
    for i, name in enumerate(objects):
        pose = DEFAULT_POSES[name] if poses == "default" else random_pose(name, seed + i)
        jobs.append((name, pose, trials, seed + i, os.path.join(out, f"{name}-{poses}")))
    # the one-trial figure: a fresh box session alone (nothing else running beside it)
    t0 = time.perf_counter()
    single = run_one("box", DEFAULT_POSES["box"], 1, seed, os.path.join(out, "box-one-trial"))
    one_trial_s = time.perf_counter() - t0
    with ProcessPoolExecutor(max_workers=workers or min(len(jobs), os.cpu_count() or 1)) as ex:
        rows = list(ex.map(run_one, *zip(*jobs)))
    cover = [v for r in rows for t in r["per_trial"] for v in t.values() if v is not None]
    return {"trial_wall_s": one_trial_s,
            "sim_realtime_factor": (single["sim_time_s"] or 0.0) / single["wall_s"],
            "physics_realtime_factor": (single["sim_time_s"] or 0.0) / single["physics_wall_s"],
            "trial_phases": single["phases"],
            "objects": {r["object"]: r for r in rows},
            "coverage_95": float(np.mean(cover)) if cover else None, "n_covered": len(cover),
            "poses": poses, "out": out}


# issue 6's bar for this bench (`--check`): every trial complete, the fused estimate within 3 % of
# the truth, the truth inside the per-trial 95 % interval for >= 90 % of (object, parameter, trial),
# the flashlight's yaw under 2 deg in every press-and-pull
BAR_REL_ERR, BAR_COVERAGE, BAR_YAW_DEG = 0.03, 0.90, 2.0


def misses(r: dict) -> list[str]:
    """Where a run falls short of the bar, one line each; empty when it holds."""
    out = []
    for name, row in r["objects"].items():
        if row["status"] != "complete" or row["trials_complete"] != row["trials"]:
            out.append(f"{name}: {row['trials_complete']}/{row['trials']} trials, status {row['status']}")
        for k in PARAMS:
            f = row["fused"][k]
            if f is None or not abs(f["rel_err"]) < BAR_REL_ERR:
                out.append(f"{name}: {k} " + ("not identified" if f is None else
                                               f"{100 * f['rel_err']:+.2f} % off, over {100 * BAR_REL_ERR:.0f} %"))
        yaw = row.get("max_trial_yaw_drift_deg")
        if name == "flashlight" and not (yaw is not None and yaw < BAR_YAW_DEG):
            out.append(f"flashlight: yaw drift {yaw} deg in one press-and-pull, {BAR_YAW_DEG} allowed")
    if r["coverage_95"] is None or not r["coverage_95"] >= BAR_COVERAGE:
        out.append(f"coverage of the per-trial 95 % intervals {r['coverage_95']}, {BAR_COVERAGE} required")
    return out


def report(r: dict) -> str:
    lines = [f"One session trial (perceive, Mode 1, near + far press-and-pull, estimate) on the box: "
             f"{r['trial_wall_s']:.1f} s wall, sim at {r['sim_realtime_factor']:.1f}x real time, its physics alone "
             f"at {r.get('physics_realtime_factor', float('nan')):.1f}x (the wall time inside stepSimulation)"]
    if r.get("trial_phases"):
        lines.append(f"  {'phase':<17} {'wall s':>7} {'sim s':>7} {'physics s':>10} {'cell':>7} {'physics':>8}")
        for name, p in r["trial_phases"].items():
            sim, phys = p.get("sim_s", 0.0), p.get("physics_wall_s", 0.0)
            cell = f"{sim / p['wall_s']:.1f}x" if sim > 0 and p["wall_s"] > 0 else "-"
            ph = f"{sim / phys:.1f}x" if sim > 0 and phys > 0 else "-"
            lines.append(f"  {name:<17} {p['wall_s']:>7.2f} {sim:>7.1f} {phys:>10.2f} {cell:>7} {ph:>8}")
    lines.append(f"{r['poses']} poses; fused estimate (rel. error) | paper Table 2 (rel. error); truth in the fused 95 %: *")
    for name, row in r["objects"].items():
        cells = []
        for k, f in (("m", 1), ("z_c", 100), ("mu_t", 1)):
            c = row["fused"][k]
            p = TABLE2[name][k][0]
            if c is None:
                cells.append(f"{k} -")
                continue
            cells.append(f"{k} {c['mean'] * f:.4g}±{c['sd'] * f:.2g} ({100 * c['rel_err']:+.2f}%){'*' if c['in_ci95'] else ' '}"
                         f" | {p * f:.4g} ({100 * (p - c['truth']) / c['truth']:+.1f}%)")
        drift = (f", yaw drift {row['yaw_drift_deg']:+.2f} deg over the session, at most {row['max_trial_yaw_drift_deg']:.2f} "
                 f"deg in one press-and-pull" if row.get("yaw_drift_deg") is not None else "")
        lines.append(f"  {name:<11}{row['trials_complete']}/{row['trials']} trials, {row['pivots']} pivots, "
                     f"{row['attempts']} attempts over {row['edges']} edges, {row['wall_s'] / row['trials']:.0f} s/trial{drift}")
        lines.append("             " + "   ".join(cells))
    if r["coverage_95"] is not None:
        lines.append(f"  truth inside the per-trial 95 % interval: {100 * r['coverage_95']:.1f} % of {r['n_covered']} "
                     f"(object, parameter, trial)")
    lines.append(f"  trial directories: {r['out']}")
    return "\n".join(lines)
