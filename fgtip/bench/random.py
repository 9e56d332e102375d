"""Random-object bench: N objects nobody tuned for (boxes and hexagonal mesh prisms drawn by
`scenes.random_objects.draw` from issue 21's ranges, at poses in the working band, inside the
press-and-pull's envelope in this cell - the draws outside it are listed, not run), one session
trial each with noise on and the defaults - what a new user gets from
`python -m fgtip.session --object their.urdf --pose X,Y,YAW`. Per object: the outcome, each of
m, z_c, mu_t's error against the URDF's truth and whether the fused 95 % interval holds it;
overall: how many complete, the largest error, the share of intervals that cover, and how many
objects have all three within 3 %. Sessions run in parallel processes, one per core."""
from __future__ import annotations

import os
import tempfile
from concurrent.futures import ProcessPoolExecutor

from fgtip.bench.session import PARAMS, run_one

WITHIN = 0.03  # the bound on |rel. error|


def _one(case, out: str) -> dict:
    d = os.path.join(out, case.name)
    os.makedirs(d, exist_ok=True)
    path = case.write(d)
    try:
        row = run_one(path, case.pose, 1, case.seed, os.path.join(d, "session"))
    except Exception as e:  # noqa: BLE001 - a bench row records any failure and goes on
        row = {"status": f"error: {type(e).__name__}: {e}", "fused": {}}
    row.update(object=case.name, kind=type(case).__name__.removesuffix("Case").lower(), urdf=path,
               shape={"W": case.W, "D": case.D, "H": case.H}, truth=case.truth(), pose=list(case.pose),
               seed=case.seed)
    return row


def run(objects: int = 24, seed: int = 1, out: str | None = None, workers: int | None = None) -> dict:
    from scenes.random_objects import draw, press_to_tip
    out = out or tempfile.mkdtemp(prefix="fgtip-bench-random-")
    rejected = []
    cases = draw(objects, seed, rejected=rejected)
    with ProcessPoolExecutor(max_workers=workers or min(len(cases), os.cpu_count() or 1)) as ex:
        rows = list(ex.map(_one, cases, [out] * len(cases)))
    complete = [r for r in rows if r["status"] == "complete" and all(r["fused"].get(k) for k in PARAMS)]
    errs = [abs(r["fused"][k]["rel_err"]) for r in complete for k in PARAMS]
    cover = [r["fused"][k]["in_ci95"] for r in complete for k in PARAMS]
    within = [r for r in complete if all(abs(r["fused"][k]["rel_err"]) <= WITHIN for k in PARAMS)]
    return {"objects": objects, "seed": seed, "complete": len(complete),
            "max_abs_err": max(errs) if errs else None,
            "coverage_95": sum(cover) / len(cover) if cover else None,
            "within_3pct": len(within), "cases": rows, "out": out,
            "outside_envelope": [{"object": c.name, "truth": c.truth(), "press_to_tip_N": list(press_to_tip(c))}
                                 for c in rejected]}


def report(r: dict) -> str:
    from scenes.random_objects import Ranges
    lines = [f"{r['objects']} random objects (seed {r['seed']}), one session trial each; rel. error of the fused "
             f"estimate, * truth outside its 95 % interval, ! beyond {100 * WITHIN:.0f} %",
             f"  {'object':<11}{'kind':<7}{'W x D x H [m]':<21}{'m [kg]':>7}{'x_c':>7}{'z_c':>7}{'mu_t':>6}   "
             f"{'m':>9}{'z_c':>9}{'mu_t':>9}  outcome"]
    for c in r["cases"]:
        s, t = c["shape"], c["truth"]
        cells = []
        for k in PARAMS:
            f = c["fused"].get(k)
            cells.append(f"{'-':>9}" if not f else
                         f"{100 * f['rel_err']:+7.2f}{'*' if not f['in_ci95'] else ' '}"
                         f"{'!' if abs(f['rel_err']) > WITHIN else ' '}")
        lines.append(f"  {c['object']:<11}{c['kind']:<7}{s['W']:.3f} x {s['D']:.3f} x {s['H']:.3f}  {t['m']:7.3f}"
                     f"{t['x_c']:7.4f}{t['z_c']:7.4f}{t['mu_t']:6.3f}   {''.join(cells)}  {c['status']}")
    e, cov = r["max_abs_err"], r["coverage_95"]
    err = "-" if e is None else f"{100 * e:.2f} %"
    cover = "-" if cov is None else f"{100 * cov:.1f} %"
    lines.append(f"  complete {r['complete']}/{r['objects']}; all three within {100 * WITHIN:.0f} %: "
                 f"{r['within_3pct']}/{r['objects']}; largest |error| {err}; truth inside the 95 % interval: "
                 f"{cover} of {3 * r['complete']}")
    if r.get("outside_envelope"):
        lines.append(f"  drawn but not run, outside the press envelope (an edge needs more than "
                     f"{Ranges().envelope_press_N:.0f} N of press to tip first): " + ", ".join(
                         f"{o['object']} ({max(o['press_to_tip_N']):.0f} N)" for o in r["outside_envelope"]))
    lines.append(f"  session directories: {r['out']}")
    return "\n".join(lines)
