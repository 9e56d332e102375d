"""What a sweep's results.jsonl says: the admissible region as inequalities read off the data,
the outcomes and errors over pairs of swept parameters (matplotlib PNGs), and an HTML page.

A case is **good** when its session completed and |error| of each of m, z_c and mu_t is within
`bound` (3 % by default, issue 6's bar). Faults (the sweep's, not the method's) are left out.

- One-parameter rules, per criterion (good; complete; |m|, |z_c|, |mu_t| error within the bound
  among the complete cases): along each swept parameter p, the widest "p <= t" (or "p >= t")
  inside which at least `level` (95 %) of the cases meet the criterion, with at least
  `min_support` cases; stated with the count, its Clopper-Pearson 95 % interval and the rate
  outside. A parameter whose rule would keep every case, or whose outside does as well as its
  inside, gives none. The tolerance is what lets a rule through the other parameters' failures
  on Latin-hypercube data (a low-mu_t table slide beside a fine fillet).
- The region: a box over all swept parameters at once, by peeling (Friedman & Fisher's PRIM
  without pasting): repeatedly cut off the `peel` fraction of the remaining cases at whichever
  side of whichever parameter leaves the highest rate of good cases; the box is the widest on
  that path with at least `level` good and `min_support` cases, stated by the sides it cut.

They say where the sweep saw the method work, not why."""
from __future__ import annotations

import html
import json
import math
import os
from dataclasses import dataclass

import numpy as np
from scipy.stats import binomtest, fisher_exact, wilcoxon
from scipy.stats import t as student_t

from fgtip.sweep.run import RESULTS, latest

JUDGED = ("m", "z_c", "mu_t")
CRITERIA = ("good", "complete") + JUDGED


@dataclass(frozen=True)
class Rule:
    criterion: str  # CRITERIA: what the cases inside meet
    param: str
    op: str  # "<=" | ">="
    bound: float  # the inequality's threshold, in the parameter's unit
    inside: int  # cases inside the rule (of the criterion's population)
    inside_ok: int  # of which meet the criterion
    outside: int
    outside_ok: int
    ci95: tuple[float, float]  # Clopper-Pearson interval of inside_ok / inside

    def text(self, err_bound: float) -> str:
        return (f"{self.param} {self.op} {self.bound:.3g}: {describe(self.criterion, err_bound)} in {self.inside_ok} of "
                f"{self.inside} {population(self.criterion)} ({_ci(self.ci95)}); outside it {self.outside_ok} of {self.outside}")


@dataclass(frozen=True)
class Region:
    sides: tuple[tuple[str, str, float], ...]  # (param, op, bound): the sides the peeling cut
    inside: int
    inside_ok: int  # good cases inside
    ci95: tuple[float, float]
    outside: int
    outside_ok: int

    def text(self, err_bound: float) -> str:
        box = " and ".join(f"{p} {op} {b:.3g}" for p, op, b in self.sides) or "the whole sweep"
        return (f"{box}: {describe('good', err_bound)} in {self.inside_ok} of {self.inside} cases ({_ci(self.ci95)}); "
                f"outside it {self.outside_ok} of {self.outside}")


def describe(criterion: str, err_bound: float) -> str:
    b = f"{100 * err_bound:.0f} %"
    return {"good": f"complete with m, z_c and mu_t within {b}", "complete": "complete"}.get(
        criterion, f"|{criterion} error| <= {b}")


def population(criterion: str) -> str:
    return "complete cases" if criterion in JUDGED else "cases"


def _ci(ci: tuple[float, float]) -> str:
    return f"95 % CI {100 * ci[0]:.0f}-{100 * ci[1]:.0f} %"


def clopper_pearson(k: int, n: int) -> tuple[float, float]:
    c = binomtest(k, n).proportion_ci(0.95, method="exact")
    return float(c.low), float(c.high)


def load(out: str) -> list[dict]:
    """Each case's last row (a retried fault's new row stands over the old), its parameters
    completed with Params' defaults (a row written before a parameter existed lacks it)."""
    from fgtip.sweep.objects import Params
    defaults = Params().as_dict()
    return [{**r, "params": {**defaults, **r.get("params", {})}} for r in latest(out).values()]


def good(row: dict, bound: float) -> bool:
    e = row.get("errors") or {}
    return row.get("outcome") == "complete" and all(e.get(k) is not None and abs(e[k]) <= bound for k in JUDGED)


def judged(rows: list[dict], criterion: str, bound: float) -> tuple[list[dict], np.ndarray]:
    """The criterion's population (no faults; the complete cases for an error) and who meets it."""
    rows = [r for r in rows if r.get("outcome") != "fault"]
    if criterion == "good":
        return rows, np.array([good(r, bound) for r in rows], bool)
    if criterion == "complete":
        return rows, np.array([r.get("outcome") == "complete" for r in rows], bool)
    rows = [r for r in rows if r.get("outcome") == "complete" and (r.get("errors") or {}).get(criterion) is not None]
    return rows, np.array([abs(r["errors"][criterion]) <= bound for r in rows], bool)


def swept(rows: list[dict]) -> list[str]:
    """The numeric parameters that take more than one value."""
    out = []
    for k in rows[0]["params"] if rows else []:
        vals = {r["params"][k] for r in rows}
        if len(vals) > 1 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            out.append(k)
    return out


def rules(rows: list[dict], bound: float = 0.03, level: float = 0.95, min_support: int = 5,
          criteria: tuple[str, ...] = CRITERIA, alpha: float = 0.05) -> list[Rule]:
    out = []
    names = swept(rows)
    tests = 2 * len(names)  # Bonferroni over the parameters and sides tried for a criterion
    for crit in criteria:
        pop, ok = judged(rows, crit, bound)
        if not pop:
            continue
        for k in names:
            v = np.array([r["params"][k] for r in pop], float)
            for op in ("<=", ">="):
                best = None
                for t in np.unique(v):
                    inside = v <= t if op == "<=" else v >= t
                    n = int(inside.sum())
                    if n >= min_support and ok[inside].sum() >= level * n and (
                            best is None or (t > best if op == "<=" else t < best)):
                        best = t
                if best is None:
                    continue
                inside = v <= best if op == "<=" else v >= best
                n, n_ok = int(inside.sum()), int(ok[inside].sum())
                m, m_ok = int((~inside).sum()), int(ok[~inside].sum())
                if m == 0 or fisher_exact([[n_ok, n - n_ok], [m_ok, m - m_ok]], alternative="greater")[1] >= alpha / tests:
                    continue  # the whole sweep, or outside not worse beyond chance: no boundary along this parameter
                out.append(Rule(crit, k, op, float(best), n, n_ok, m, m_ok, clopper_pearson(n_ok, n)))
    return sorted(out, key=lambda r: (CRITERIA.index(r.criterion), -r.inside))


def region(rows: list[dict], bound: float = 0.03, level: float = 0.95, min_support: int = 5,
           peel: float = 0.05) -> Region | None:
    """The peeled box of good cases (see the module's docstring); None when no box on the path
    has `level` good."""
    pop, ok = judged(rows, "good", bound)
    names = swept(pop)
    if not pop or not names:
        return None
    X = np.array([[r["params"][k] for k in names] for r in pop], float)
    keep = np.ones(len(pop), bool)
    sides: dict[tuple[int, str], float] = {}
    path = [(keep.copy(), dict(sides))]
    while keep.sum() > min_support:
        best = None
        for j in range(len(names)):
            x = X[keep, j]
            n_cut = max(1, int(round(peel * keep.sum())))
            for op, t in (("<=", np.sort(x)[::-1][n_cut - 1]), (">=", np.sort(x)[n_cut - 1])):
                # "<=": cut the n_cut largest; the kept side is below them
                k2 = keep & ((X[:, j] < t) if op == "<=" else (X[:, j] > t))
                if k2.sum() < min_support or k2.sum() == keep.sum():
                    continue
                rate = ok[k2].mean()
                if best is None or rate > best[0]:
                    best = (rate, j, op, k2)
        if best is None:
            break
        _, j, op, keep = best
        kept = X[keep, j]
        sides[(j, op)] = float(kept.max() if op == "<=" else kept.min())
        path.append((keep.copy(), dict(sides)))
    def inside(sd):
        k2 = np.ones(len(pop), bool)
        for (j, op), b in sd.items():
            k2 &= (X[:, j] <= b) if op == "<=" else (X[:, j] >= b)
        return k2

    def holds(k2):
        return k2.sum() >= min_support and ok[k2].sum() >= level * k2.sum()
    first = next((d for k2, d in path if holds(k2)), None)  # the widest box on the path that holds (the path narrows)
    if first is None:
        return None
    sd = first
    while sd:  # then drop the sides it holds without, widest result first (peeling cuts sides that do not matter)
        wider = [(int(inside(d).sum()), d) for d in ({q: b for q, b in sd.items() if q != side} for side in sd)]
        wider = [(n, d) for n, d in wider if holds(inside(d))]
        if not wider:
            break
        sd = max(wider, key=lambda t: t[0])[1]
    k2 = inside(sd)
    n, n_ok, m, m_ok = int(k2.sum()), int(ok[k2].sum()), int((~k2).sum()), int(ok[~k2].sum())
    cut = tuple((names[j], op, b) for (j, op), b in sorted(sd.items(), key=lambda kv: (names[kv[0][0]], kv[0][1])))
    return Region(cut, n, n_ok, clopper_pearson(n_ok, n), m, m_ok)


def coverage(rows: list[dict]) -> dict:
    """Per parameter, how many complete cases' 95 % intervals hold the truth, of how many."""
    out = {}
    for k in ("m", "z_c", "x_c", "mu_t"):
        c = [r["covered"][k] for r in rows if r.get("outcome") == "complete" and (r.get("covered") or {}).get(k) is not None]
        if c:
            out[k] = {"held": int(sum(c)), "of": len(c)}
    return out


def reach_area(rows: list[dict]) -> dict | None:
    """Where x and y were swept on a regular grid, one case per cell: the table area [m^2] whose
    cells completed (each cell the grid's step in x times its step in y). None otherwise."""
    rows = [r for r in rows if r.get("outcome") != "fault"]
    if not rows or not {"x", "y"} <= set(swept(rows)):
        return None
    xs, ys = (np.unique([r["params"][k] for r in rows]) for k in ("x", "y"))
    if len(xs) < 2 or len(ys) < 2 or len({(r["params"]["x"], r["params"]["y"]) for r in rows}) != len(rows):
        return None
    dx, dy = np.diff(xs), np.diff(ys)
    if not (np.allclose(dx, dx[0]) and np.allclose(dy, dy[0])):
        return None
    cell = float(dx[0] * dy[0])
    n = sum(r["outcome"] == "complete" for r in rows)
    return {"cells": len(rows), "complete": n, "cell_m2": cell, "complete_m2": n * cell,
            "x_m": [float(xs[0]), float(xs[-1])], "y_m": [float(ys[0]), float(ys[-1])]}


def policy_table(rows: list[dict], bound: float = 0.03) -> dict | None:
    """Per policy, over the objects run under every policy of the sweep (the same objects and
    seeds): success, attempts per edge, press forces, limit violations, errors; with the planner
    and one other, `planner_minus`: paired_difference of each judged |error| over the objects both
    completed. None with one policy."""
    pols = sorted({r.get("policy", "planner") for r in rows})
    if len(pols) < 2:
        return None
    by_obj: dict[str, dict[str, dict]] = {}
    for r in rows:
        by_obj.setdefault(r.get("object", r["id"]), {})[r.get("policy", "planner")] = r
    paired = [o for o in by_obj.values() if set(o) == set(pols) and all(x.get("outcome") != "fault" for x in o.values())]
    both = [o for o in paired if all(x["outcome"] == "complete" for x in o.values())]
    table = {"objects": len(paired), "complete_under_all": len(both), "policies": {}}
    for p in pols:
        rs = [o[p] for o in paired]
        edges = [max(r.get("edges") or 1, 1) for r in rs]
        per_edge = [r.get("attempts", 0) / e for r, e in zip(rs, edges)]
        on_both = [o[p] for o in both]

        def med(k, on=on_both):
            v = [abs(r["errors"][k]) for r in on if (r.get("errors") or {}).get(k) is not None]
            return float(np.median(v)) if v else None
        table["policies"][p] = {
            "complete": sum(r["outcome"] == "complete" for r in rs),
            "good": sum(good(r, bound) for r in rs),
            "attempts_per_edge": float(np.mean(per_edge)) if per_edge else None,
            "attempts_per_edge_complete_under_all": float(np.mean([r.get("attempts", 0) / max(r.get("edges") or 1, 1)
                                                                   for r in on_both])) if on_both else None,
            "press_total_N": float(np.mean([r.get("press_total_N") or 0.0 for r in rs])) if rs else None,
            "press_max_N": float(max((r.get("press_N") or 0.0 for r in rs), default=0.0)),
            "limit_violations": int(sum(r.get("violations") or 0 for r in rs)),
            "median_abs_error_complete_under_all": {k: med(k) for k in JUDGED},
            "outcomes": {k: sum(r["outcome"] == k for r in rs) for k in sorted({r["outcome"] for r in rs})},
        }
    if "planner" in pols and len(pols) == 2:
        other = next(p for p in pols if p != "planner")
        table["planner_minus"] = {"policy": other, **{k: paired_difference(
            [((o["planner"].get("errors") or {}).get(k), (o[other].get("errors") or {}).get(k)) for o in both])
            for k in JUDGED}}
    return table


def paired_difference(pairs: list[tuple[float | None, float | None]], level: float = 0.95) -> dict | None:
    """|error| under one policy minus under the other, object by object (the same object and
    seed, so what the object does to both cancels): the mean with its Student-t interval at
    `level`, the median, how many objects the first does worse on, and the one-sided Wilcoxon
    signed-rank p under the alternative that the first's |error| is the larger (scipy; ties,
    a difference of exactly 0, are dropped from that test, not from n). None below 5 pairs with
    both errors finite."""
    d = np.array([abs(a) - abs(b) for a, b in pairs if a is not None and b is not None
                  and math.isfinite(a) and math.isfinite(b)], float)
    if len(d) < 5:
        return None
    half = float(student_t.ppf(0.5 + level / 2, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d)))
    p = float(wilcoxon(d, alternative="greater").pvalue) if np.any(d != 0) else 1.0
    return {"n": int(len(d)), "mean": float(d.mean()), "ci": [float(d.mean()) - half, float(d.mean()) + half],
            "median": float(np.median(d)), "worse_on": int((d > 0).sum()), "p_worse": p}


def plots(rows: list[dict], out_dir: str, bound: float = 0.03) -> list[str]:
    """One PNG per pair of swept parameters: each case a point, its colour the outcome (good,
    complete but outside the bound, not complete), its size the largest |error|."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = swept(rows)
    files = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            fig, ax = plt.subplots(figsize=(4.6, 3.8))
            for label, colour, pick in (("good", "#2ca02c", lambda r: good(r, bound)),
                                        (f"complete, an error > {100 * bound:.0f} %", "#ff7f0e",
                                         lambda r: r.get("outcome") == "complete" and not good(r, bound)),
                                        ("not complete", "#d62728", lambda r: r.get("outcome") != "complete")):
                sel = [r for r in rows if pick(r)]
                if not sel:
                    continue
                worst = [max((abs(v) for v in (r.get("errors") or {}).values() if v is not None), default=0.0) for r in sel]
                ax.scatter([r["params"][a] for r in sel], [r["params"][b] for r in sel], c=colour, label=label,
                           s=[20 + 400 * min(w, 0.25) for w in worst], alpha=0.7, edgecolors="none")
            files.append(_save(fig, ax, a, b, f"{len(rows)} cases: outcome over {a} and {b}", out_dir, f"{a}__{b}.png", 72))
    return files


def _save(fig, ax, xlabel: str, ylabel: str, title: str, out_dir: str, name: str, dpi: int) -> str:
    import matplotlib.pyplot as plt
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, name), dpi=dpi)
    plt.close(fig)
    return name


def error_plots(rows: list[dict], out_dir: str, bound: float = 0.03) -> list[str]:
    """One PNG per swept parameter: the complete cases' m, z_c and mu_t errors over it, the
    bound's band shaded, and where cases did not complete."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    files = []
    done = [r for r in rows if r.get("outcome") == "complete"]
    for a in swept(rows):
        fig, ax = plt.subplots(figsize=(5.2, 3.4))
        ax.axhspan(-100 * bound, 100 * bound, color="#dddddd", zorder=0, label=f"±{100 * bound:.0f} %")
        for k, mark in zip(JUDGED, ("o", "s", "^")):
            pts = [(r["params"][a], 100 * r["errors"][k]) for r in done if (r.get("errors") or {}).get(k) is not None]
            if pts:
                ax.scatter(*zip(*pts), s=10, marker=mark, alpha=0.6, label=f"{k} error")
        bad = [r["params"][a] for r in rows if r.get("outcome") not in ("complete", "fault")]
        if bad:
            ax.plot(bad, [0.0] * len(bad), "x", color="#d62728", label="not complete")
        files.append(_save(fig, ax, a, "error [%]", f"{len(done)} complete of {len(rows)} cases: errors over {a}", out_dir,
                           f"errors__{a}.png", 80))
    return files


def write(out: str, bound: float = 0.03, level: float = 0.95) -> dict:
    """report.json, report.html and the plots in out/report/; returns the summary."""
    rows = load(out)
    if not rows:
        raise ValueError(f"{os.path.join(out, RESULTS)}: no cases")
    d = os.path.join(out, "report")
    os.makedirs(d, exist_ok=True)
    rs = rules(rows, bound, level)
    box = region(rows, bound, level)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.get("outcome", "?")] = counts.get(r.get("outcome", "?"), 0) + 1
    walls = [r["wall_s"] for r in rows if isinstance(r.get("wall_s"), (int, float))]
    summary = {"cases": len(rows), "outcomes": counts, "good": sum(good(r, bound) for r in rows), "bound": bound,
               "level": level, "swept": swept(rows),
               "region": None if box is None else box.text(bound), "rules": [r.text(bound) for r in rs],
               "coverage_95": coverage(rows), "policy_table": policy_table(rows, bound), "reach": reach_area(rows),
               "case_wall_s": {"mean": float(np.mean(walls)) if walls else None, "sum": float(np.sum(walls)) if walls else None}}
    pngs = error_plots(rows, d, bound) + plots(rows, d, bound)
    with open(os.path.join(d, "report.json"), "w") as f:
        json.dump(summary, f, indent=1)
    with open(os.path.join(d, "report.html"), "w") as f:
        f.write(_html(summary, pngs, rows, bound))
    return summary


def _policy_html(t: dict | None) -> str:
    if not t:
        return ""
    pols = list(t["policies"])
    rows = [("complete", "complete", "{:d}"), ("good", "good", "{:d}"), ("attempts per edge", "attempts_per_edge", "{:.2f}"),
            ("  (objects complete under all)", "attempts_per_edge_complete_under_all", "{:.2f}"),
            ("total press per case [N]", "press_total_N", "{:.1f}"), ("largest press [N]", "press_max_N", "{:.1f}"),
            ("presses beyond the limits", "limit_violations", "{:d}")]
    out = [f"<h2>Policies on the same {t['objects']} objects and seeds</h2><table><tr><th></th>"
           + "".join(f"<th>{html.escape(p)}</th>" for p in pols) + "</tr>"]
    for label, key, fmt in rows:
        out.append(f"<tr><td>{html.escape(label)}</td>" + "".join(
            "<td>–</td>" if t["policies"][p][key] is None else f"<td>{fmt.format(t['policies'][p][key])}</td>"
            for p in pols) + "</tr>")
    for k in JUDGED:
        out.append(f"<tr><td>median |{k} error| (complete under all: {t['complete_under_all']})</td>" + "".join(
            "<td>–</td>" if t["policies"][p]["median_abs_error_complete_under_all"][k] is None
            else f"<td>{100 * t['policies'][p]['median_abs_error_complete_under_all'][k]:.2f} %</td>" for p in pols) + "</tr>")
    out.append("</table>")
    d = t.get("planner_minus")
    if d is not None and any(d[k] is not None for k in JUDGED):
        out.append(f"<p>|error| under the planner minus under {html.escape(d['policy'])}, object by object, in "
                   "percentage points: " + "; ".join(
                       f"{k} {100 * v['mean']:+.2f} (95 % {100 * v['ci'][0]:+.2f} .. {100 * v['ci'][1]:+.2f}; the "
                       f"planner's larger on {v['worse_on']} of {v['n']}; one-sided Wilcoxon p {v['p_worse']:.3g}, "
                       "H1: the planner's larger)" for k in JUDGED if (v := d[k]) is not None) + "</p>")
    return "".join(out)


def _html(s: dict, pngs: list[str], rows: list[dict], bound: float) -> str:
    def pct(v):
        return "–" if v is None else f"{100 * v:+.1f} %"
    tally = ", ".join(f"{html.escape(k)} {v}" for k, v in sorted(s["outcomes"].items()))
    head = (f"<h1>Sweep: {s['cases']} cases</h1><p>" + tally
            + f"; good (complete, m, z_c, mu_t within {100 * bound:.0f} %): {s['good']}</p>")
    rule = ("<h2>Admissible region, read off the data</h2><p>" + html.escape(s["region"] or "no box with "
            f"{100 * s['level']:.0f} % good cases") + "</p><h3>One parameter at a time</h3>"
            + ("<ul>" + "".join(f"<li>{html.escape(t)}</li>" for t in s["rules"]) + "</ul>" if s["rules"]
               else "<p>No one-parameter rule.</p>"))
    cov = s.get("coverage_95") or {}
    rule += ("<p>95 % intervals holding the truth (complete cases): " + ", ".join(
        f"{k} {v['held']} of {v['of']}" for k, v in cov.items()) + "</p>") if cov else ""
    rule += _policy_html(s.get("policy_table"))
    a = s.get("reach")
    rule += (f"<h2>Reach</h2><p>{a['complete']} of {a['cells']} cells complete ({a['cell_m2']:.4f} m² each): "
             f"{a['complete_m2']:.3f} m² of the grid x {a['x_m'][0]:g}..{a['x_m'][1]:g} m, y {a['y_m'][0]:g}..{a['y_m'][1]:g} m"
             "</p>") if a else ""
    figs = "".join(f'<img src="{html.escape(p)}" alt="{html.escape(p)}">' for p in pngs)
    cols = s["swept"]
    table = ("<table><tr><th>id</th>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols)
             + "<th>outcome</th><th>m</th><th>z_c</th><th>mu_t</th></tr>" + "".join(
                 f"<tr><td>{html.escape(r['id'])}</td>" + "".join(f"<td>{r['params'][c]:.4g}</td>" for c in cols)
                 + f"<td>{html.escape(r.get('outcome', '?'))}</td>"
                 + "".join(f"<td>{pct((r.get('errors') or {}).get(k))}</td>" for k in JUDGED) + "</tr>" for r in rows)
             + "</table>")
    css = "body{font-family:sans-serif;max-width:1100px;margin:auto}img{width:32%}td,th{padding:2px 6px;font-size:12px}"
    return (f"<!doctype html><html><head><meta charset=utf-8><style>{css}</style></head>"
            f"<body>{head}{rule}{figs}{table}</body></html>\n")

