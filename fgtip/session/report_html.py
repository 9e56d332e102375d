"""report.html: one self-contained page to judge a session by - the estimate against the truth
(sim) and the paper's Table 2 with 95 % intervals, the moment-tilt data of every tipped trial
with the fitted model, Mode 1's force with its slip onset, the press attempts, the posterior's
95 % ellipses (fused and per trial) and the live posterior while the object tipped."""
from __future__ import annotations

import html
import math

import numpy as np

from core.models.residuals import tilt, tip_torque
from fgtip.estimator import Result
from fgtip.graph.problem import edge_geometry
from fgtip.paper import TABLE2
from fgtip.session.svg import COLOURS, Plot

SCALE = {"m": (1.0, "kg"), "z_c": (100.0, "cm"), "x_c": (100.0, "cm"), "mu_t": (1.0, ""), "theta_star": (180 / math.pi, "deg")}
CSS = ("body{font-family:sans-serif;max-width:1100px;margin:1em auto;color:#222}table{border-collapse:collapse;margin:.5em 0}"
       "td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f3f3f3}td.l,th.l{text-align:left}"
       ".bad{color:#b00}.ok{color:#070}.figs{display:flex;flex-wrap:wrap;gap:8px}")


def _fmt(v, f=1.0, p=4):
    return "–" if v is None else f"{v * f:.{p}g}"


def estimate_table(rep: dict) -> str:
    gt = rep.get("ground_truth") or {}
    paper = TABLE2.get(rep.get("object") or "", {})
    rows = ["<tr><th class=l>parameter</th><th>estimate ± SD</th><th>95 % interval</th><th>truth</th>"
            "<th>rel. error</th><th>truth in 95 %</th><th>paper Table 2</th><th>paper rel. error</th></tr>"]
    for k, e in rep["estimates"].items():
        f, unit = SCALE[k]
        label = f"{k} [{unit}]" if unit else k
        if e.get("mean") is None:
            rows.append(f"<tr><td class=l>{label}</td><td colspan=7 class=l>not identified</td></tr>")
            continue
        t = gt.get(k)
        rel = inside = ""
        if isinstance(t, (int, float)) and t:
            rel = f"{100 * (e['mean'] - t) / t:+.2f} %"
            ok = e["ci95"][0] <= t <= e["ci95"][1]
            inside = f"<span class={'ok' if ok else 'bad'}>{'yes' if ok else 'no'}</span>"
        p = paper.get(k)
        prel = f"{100 * (p[0] - t) / t:+.1f} %" if p and isinstance(t, (int, float)) and t else ""
        rows.append(f"<tr><td class=l>{label}</td><td>{_fmt(e['mean'], f, 5)} ± {_fmt(e['sd'], f, 3)}</td>"
                    f"<td>[{_fmt(e['ci95'][0], f, 5)}, {_fmt(e['ci95'][1], f, 5)}]</td>"
                    f"<td>{_fmt(t, f, 5) if isinstance(t, (int, float)) else '–'}</td>"
                    f"<td>{rel}</td><td>{inside}</td>"
                    f"<td>{'' if not p else f'{p[0] * f:.4g} ± {p[1] * f:.2g}'}</td><td>{prel}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def trials_table(rep: dict) -> str:
    rows = ["<tr><th>trial</th><th>edge</th><th>group</th><th class=l>status</th><th>m [kg]</th><th>z_c [cm]</th>"
            "<th>mu_t</th><th>max tilt [deg]</th><th>attempts</th><th>predictive: inside 95 %</th></tr>"]
    for t in rep["trials"]:
        est = t.get("estimates") or {}
        cell = lambda k, f, est=est: (f"{_fmt(est[k]['mean'], f, 4)} ± {_fmt(est[k]['sd'], f, 2)}"  # noqa: E731
                             if est.get(k) and est[k].get("mean") is not None else "–")
        tilt = t.get("max_tilt_rad")
        pc = t.get("predictive")
        pred = f"{100 * pc['inside_95']:.0f} % {'ok' if pc['passed'] else 'FAILS'}" if pc else "–"
        rows.append(f"<tr><td>{t['index']:02d}</td><td>{t.get('edge', '')}</td><td>{t.get('group', '')}</td>"
                    f"<td class=l>{html.escape(t['status'] + (': ' + t['reason'] if t.get('reason') else ''))}</td>"
                    f"<td>{cell('m', 1)}</td><td>{cell('z_c', 100)}</td><td>{cell('mu_t', 1)}</td>"
                    f"<td>{_fmt(tilt, 180 / math.pi, 3)}</td><td>{len(t.get('press_attempts', []))}</td><td>{pred}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def attempts_table(rep: dict) -> str:
    rows = ["<tr><th>trial</th><th>#</th><th>press [N]</th><th>a [mm]</th><th>h [mm]</th><th>P(tip) planned</th>"
            "<th class=l>outcome</th><th>peak pull [N]</th><th>arc [deg]</th><th class=l>stop / detail</th></tr>"]
    for t in rep["trials"]:
        for i, a in enumerate(t.get("press_attempts", []), start=1):
            g = lambda k, f=1.0, p=3, a=a: _fmt(a.get(k), f, p)  # noqa: E731
            stop_detail = str(a.get("stop", "")) + ("; " + a["detail"] if a.get("detail") else "")
            rows.append(f"<tr><td>{t['index']:02d}</td><td>{i}</td><td>{g('press_N')}</td><td>{g('a', 1e3)}</td>"
                        f"<td>{g('h', 1e3)}</td><td>{g('p_tip', 1, 2)}</td>"
                        f"<td class=l>{a.get('planner_outcome', a['outcome'])}</td>"
                        f"<td>{g('peak_pull_N')}</td><td>{g('theta_reached_deg', 1, 3)}</td>"
                        f"<td class=l>{html.escape(stop_detail)}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def moment_plot(res: Result) -> str:
    """Measured moment about the true pivot (bias and pivot offset removed) against the tilt, per
    tipped trial, and the fitted model m g (x cos - z sin) +- b."""
    post = res.fused
    p = Plot("moment balance about the pivot: data and fitted model", "tilt theta [deg]", "tau_O,y [N m]")
    v = dict(zip(post.names, post.mean))
    rho, arm_shift = edge_geometry(res.settings)
    for i, (idx, prep) in enumerate(sorted(res.prepared.items())):
        nu = post.nuisance.get(idx)
        if nu is None:
            continue
        c = COLOURS[i % len(COLOURS)]
        blk = prep.block
        get = lambda k, nu=nu: np.asarray(nu[k]["mean"], float)  # noqa: E731
        b = float(get("b")[0])
        r, _ = tip_torque(blk, v["m"], v["x_c"], v["z_c"], v.get("width", 0.0), b, get("delta"), get("drift"),
                          get("offset"), rho=rho, arm_shift=arm_shift)
        theta, _ = tilt(blk, get("delta"), rho)
        x_arm = (v.get("width", 0.0) - v["x_c"] if blk.far_edge else v["x_c"]) + arm_shift
        h = v["z_c"] - rho
        model = v["m"] * blk.gravity * (x_arm * np.cos(theta) - h * np.sin(theta))
        measured = r + model + blk.sign * b
        keep = np.linspace(0, len(theta) - 1, min(len(theta), 500)).astype(int)
        p.points(np.degrees(theta[keep]), measured[keep], c, f"trial {idx:02d} ({'far' if blk.far_edge else 'near'})")
        grid = np.linspace(0, theta.max(), 60)
        fit = v["m"] * blk.gravity * (x_arm * np.cos(grid) - h * np.sin(grid))
        p.line(np.degrees(grid), fit + b, "#000", "", width=1)
        p.line(np.degrees(grid), fit - b, "#000", "", dash="3 3", width=1)
    return p.svg()


def predictive_plots(res: Result) -> str:
    """Per trial, the recorded moment against the tilt and the posterior predictive 95 % band
    (fgtip.graph.predictive), titled with the check's figures."""
    figs = []
    for i, (idx, c) in enumerate(sorted(res.predictive.items())):
        verdict = "passes" if c.passed else "FAILS"
        p = Plot(f"trial {idx:02d}: {100 * c.inside_95:.0f} % inside the 95 % band, max {c.max_z:.1f} SD "
                 f"({c.basis.replace('_', '-')}): {verdict}", "tilt theta [deg]", "tau_O,y [N m]", w=420, h=280)
        deg = np.degrees(c.theta)
        order = np.argsort(deg, kind="stable")
        p.points(deg, c.recorded, COLOURS[i % len(COLOURS)], "recorded")
        p.line(deg[order], c.band[order, 1], "#000", "predicted mean", width=1)
        p.line(deg[order], c.band[order, 0], "#000", "95 % band", dash="3 3", width=1)
        p.line(deg[order], c.band[order, 2], "#000", "", dash="3 3", width=1)
        figs.append(p.svg())
    return "<div class=figs>" + "".join(figs) + "</div>"


def push_plot(res: Result) -> str:
    sl = res.slip
    p = Plot("Mode 1: push force along the push, slip onset", "t [s]", "force [N]")
    if sl is None:
        return "<p>No slip onset measured in Mode 1.</p>"
    p.line(sl.t, sl.tangential, COLOURS[0], "tangential force")
    p.vline(sl.knee_t, COLOURS[1], f"slip onset, f_t = {sl.f_t:.3f} ± {sl.f_t_sd:.3f} N")
    p.line([sl.t[0], sl.t[-1]], [sl.f_t, sl.f_t], COLOURS[1], "", dash="4 3", width=1)
    return p.svg()


PAIRS = (("m", "z_c"), ("m", "mu_t"), ("x_c", "z_c"))


def ellipse_plots(rep: dict, res: Result) -> str:
    post = res.fused
    if not post.identified:
        return "<p>m is not identified: no posterior over m, x_c, z_c.</p>"
    gt = rep.get("ground_truth") or {}
    figs = []
    singles = {id(s): (i, s) for i, s in sorted(res.per_trial.items())}
    for a, b in PAIRS:
        if a not in post.names or b not in post.names:
            continue
        fa, fb = SCALE[a][0], SCALE[b][0]
        p = Plot(f"posterior 95 %: {a} vs {b}", f"{a} [{SCALE[a][1]}]", f"{b} [{SCALE[b][1]}]".replace(" []", ""), w=360, h=300)
        for k, (_idx, s) in enumerate(singles.values()):
            if s is post or a not in s.names or b not in s.names or not s.identified:
                continue
            i, j = s.index(a), s.index(b)
            p.ellipse(np.array([s.mean[i] * fa, s.mean[j] * fb]),
                      np.array([[s.cov[i, i] * fa * fa, s.cov[i, j] * fa * fb], [s.cov[i, j] * fa * fb, s.cov[j, j] * fb * fb]]),
                      "#aaa", "trials" if k == 0 else "")
        i, j = post.index(a), post.index(b)
        p.ellipse(np.array([post.mean[i] * fa, post.mean[j] * fb]),
                  np.array([[post.cov[i, i] * fa * fa, post.cov[i, j] * fa * fb],
                            [post.cov[i, j] * fa * fb, post.cov[j, j] * fb * fb]]),
                  COLOURS[0], "fused")
        if isinstance(gt.get(a), (int, float)) and isinstance(gt.get(b), (int, float)):
            p.marker(gt[a] * fa, gt[b] * fb, COLOURS[1], "truth")
        figs.append(p.svg())
    return "<div class=figs>" + "".join(figs) + "</div>"


def live_plot(tracks: dict[int, list]) -> str:
    """The streaming posterior's z_c (mean and 2 SD) against the arc's angle, per near trial."""
    p = Plot("live posterior while tipping: z_c", "arc angle [deg]", "z_c [cm]")
    for i, (idx, track) in enumerate(sorted(tracks.items())):
        pts = [(th, e["z_c"]) for _, th, e in track if e.get("z_c") and e["z_c"][0] is not None]
        if len(pts) < 2:
            continue
        th = np.degrees([q[0] for q in pts])
        mean = np.array([q[1][0] for q in pts]) * 100
        sd = np.array([q[1][1] for q in pts]) * 100
        c = COLOURS[i % len(COLOURS)]
        p.line(th, mean, c, f"trial {idx:02d}")
        p.line(th, mean + 2 * sd, c, "", dash="3 3", width=1)
        p.line(th, mean - 2 * sd, c, "", dash="3 3", width=1)
    return p.svg()


def render(rep: dict, res: Result | None, tracks: dict[int, list] | None = None) -> str:
    s = rep.get("session", {})
    head = (f"<h1>fgtip session: {html.escape(str(rep.get('object')))}</h1>"
            f"<p>driver <b>{rep.get('driver')}</b> · status <b class={'ok' if s.get('status') == 'complete' else 'bad'}>"
            f"{s.get('status', '?')}</b> (exit {s.get('exit_code', '?')}) · {s.get('trials_complete', '?')}/"
            f"{s.get('trials_requested', '?')} trials complete · {s.get('pivots', '?')} pivot(s): "
            f"{html.escape(str(s.get('pivots_reason', '')))} · x_c from <b>{rep.get('x_c_source') or '–'}</b> · "
            f"wall {s.get('wall_s', 0):.0f} s</p>")
    parts = [head, f"<p>{html.escape(rep.get('identifiability', ''))}</p>"]
    if s.get("why"):
        parts.append("<ul>" + "".join(f"<li class=bad>{html.escape(w)}</li>" for w in s["why"]) + "</ul>")
    parts += ["<h2>Estimate</h2>", estimate_table(rep)]
    if rep.get("mu_t_lower_bound"):
        parts.append(f"<p class=bad>mu_t lower bound: {html.escape(str(rep['mu_t_lower_bound']))}</p>")
    if s.get("yaw_drift_deg") is not None:
        parts.append(f"<p>object yaw drift over the session (sim truth): {s['yaw_drift_deg']:.2f} deg</p>")
    parts += ["<h2>Trials</h2>", trials_table(rep), "<h2>Press attempts</h2>", attempts_table(rep)]
    if res is not None:
        figs = [push_plot(res)]
        if res.fused is not None:
            figs.insert(0, moment_plot(res))
        if tracks:
            figs.append(live_plot(tracks))
        parts += ["<h2>Data and fits</h2>", "<div class=figs>" + "".join(figs) + "</div>"]
        if res.fused is not None:
            parts += ["<h2>Posterior</h2>", ellipse_plots(rep, res)]
        if res.predictive:
            parts += ["<h2>Posterior predictive check</h2>",
                      "<p>Each trial's recorded moment against the band the posterior predicts at its tilts "
                      "(the others' posterior where another trial over the same edge remains, else all trials'); "
                      "a trial passes with 90 % of its curve inside.</p>", predictive_plots(res)]
    if rep.get("warnings"):
        parts += ["<h2>Warnings</h2><ul>" + "".join(f"<li>{html.escape(w)}</li>" for w in rep["warnings"]) + "</ul>"]
    return (f"<!doctype html><html><head><meta charset=utf-8><title>fgtip {html.escape(str(rep.get('object')))}</title>"
            f"<style>{CSS}</style></head><body>{''.join(parts)}</body></html>\n")
