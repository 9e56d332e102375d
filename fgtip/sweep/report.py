"""What a sweep's results.jsonl says: the admissible region as one-parameter inequalities, the
outcomes and errors over pairs of swept parameters (matplotlib PNGs), and an HTML page.

A case is **good** when its session completed and |error| of each of m, z_c and mu_t is within
`bound` (3 % by default, issue 6's bar). For each swept numeric parameter p the rule "p <= t" (or
"p >= t") is the widest one whose every case is good, stated with the number of cases that
support it and how many cases lie outside it; a parameter whose good cases are not on one side
gives no rule. The rules are read off the data, one parameter at a time: they say where the
sweep saw the method work, not why."""
from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass

import numpy as np

from fgtip.sweep.run import RESULTS

JUDGED = ("m", "z_c", "mu_t")


@dataclass(frozen=True)
class Rule:
    param: str
    op: str  # "<=" | ">="
    bound: float  # the inequality's threshold, in the parameter's unit
    support: int  # good cases inside the rule (all of the cases inside)
    outside: int  # cases outside the rule
    outside_good: int  # of which good

    def text(self, err_bound: float) -> str:
        return (f"{self.param} {self.op} {self.bound:g} keeps every case complete with m, z_c and mu_t within "
                f"{100 * err_bound:.0f} % ({self.support} cases; outside it {self.outside_good} of {self.outside} good)")


def load(out: str) -> list[dict]:
    rows = []
    with open(os.path.join(out, RESULTS)) as f:
        for line in f:
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue  # a line cut short by a kill
    return rows


def good(row: dict, bound: float) -> bool:
    e = row.get("errors") or {}
    return row.get("outcome") == "complete" and all(e.get(k) is not None and abs(e[k]) <= bound for k in JUDGED)


def swept(rows: list[dict]) -> list[str]:
    """The numeric parameters that take more than one value."""
    out = []
    for k in rows[0]["params"] if rows else []:
        vals = {r["params"][k] for r in rows}
        if len(vals) > 1 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            out.append(k)
    return out


def rules(rows: list[dict], bound: float = 0.03) -> list[Rule]:
    out = []
    ok = np.array([good(r, bound) for r in rows])
    for k in swept(rows):
        v = np.array([r["params"][k] for r in rows], float)
        for op in ("<=", ">="):
            order = np.unique(v) if op == "<=" else np.unique(v)[::-1]
            best = None
            for t in order:
                inside = v <= t if op == "<=" else v >= t
                if not ok[inside].all():
                    break
                best = t
            if best is None:
                continue
            inside = v <= best if op == "<=" else v >= best
            if inside.all():
                continue  # the whole sweep: no boundary along this parameter
            out.append(Rule(k, op, float(best), int(inside.sum()), int((~inside).sum()), int(ok[~inside].sum())))
    return sorted(out, key=lambda r: -r.support)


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
            ax.set_xlabel(a)
            ax.set_ylabel(b)
            ax.legend(fontsize=7)
            ax.set_title(f"{len(rows)} cases: outcome over {a} and {b}", fontsize=8)
            fig.tight_layout()
            name = f"{a}__{b}.png"
            fig.savefig(os.path.join(out_dir, name), dpi=100)
            plt.close(fig)
            files.append(name)
    return files


def write(out: str, bound: float = 0.03) -> dict:
    """report.json, report.html and the plots in out/report/; returns the summary."""
    rows = load(out)
    if not rows:
        raise ValueError(f"{os.path.join(out, RESULTS)}: no cases")
    d = os.path.join(out, "report")
    os.makedirs(d, exist_ok=True)
    rs = rules(rows, bound)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.get("outcome", "?")] = counts.get(r.get("outcome", "?"), 0) + 1
    walls = [r["wall_s"] for r in rows if isinstance(r.get("wall_s"), (int, float))]
    summary = {"cases": len(rows), "outcomes": counts, "good": sum(good(r, bound) for r in rows), "bound": bound,
               "swept": swept(rows), "rules": [r.text(bound) for r in rs],
               "case_wall_s": {"mean": float(np.mean(walls)) if walls else None, "sum": float(np.sum(walls)) if walls else None}}
    pngs = plots(rows, d, bound)
    with open(os.path.join(d, "report.json"), "w") as f:
        json.dump(summary, f, indent=1)
    with open(os.path.join(d, "report.html"), "w") as f:
        f.write(_html(summary, pngs, rows, bound))
    return summary


def _html(s: dict, pngs: list[str], rows: list[dict], bound: float) -> str:
    def pct(v):
        return "–" if v is None else f"{100 * v:+.1f} %"
    tally = ", ".join(f"{html.escape(k)} {v}" for k, v in sorted(s["outcomes"].items()))
    head = (f"<h1>Sweep: {s['cases']} cases</h1><p>" + tally
            + f"; good (complete, m, z_c, mu_t within {100 * bound:.0f} %): {s['good']}</p>")
    rule = "<h2>Admissible region, read off the data</h2><ul>" + "".join(
        f"<li>{html.escape(t)}</li>" for t in s["rules"]) + "</ul>" if s["rules"] else "<p>No one-parameter rule.</p>"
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

