"""Small inline-SVG plots for the self-contained report.html: lines, points, reference lines,
ellipses, axes with ticks. Hand-written because the design card's dependencies have no plotting
library, and a report must open in a browser with nothing beside it."""
from __future__ import annotations

import html
import math

import numpy as np

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    span = hi - lo
    if span <= 0:
        return [lo]
    step = 10 ** math.floor(math.log10(span / n))
    for m in (1, 2, 5, 10):
        if span / (m * step) <= n:
            step *= m
            break
    return list(np.arange(math.ceil(lo / step) * step, hi + 1e-12 * span, step))


class Plot:
    def __init__(self, title: str, xlabel: str, ylabel: str, w: int = 520, h: int = 320):
        self.title, self.xlabel, self.ylabel, self.w, self.h = title, xlabel, ylabel, w, h
        self.items: list[tuple] = []
        self.x_rng = [math.inf, -math.inf]
        self.y_rng = [math.inf, -math.inf]

    def _grow(self, x, y) -> None:
        x, y = np.asarray(x, float), np.asarray(y, float)
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.any():
            self.x_rng = [min(self.x_rng[0], x[ok].min()), max(self.x_rng[1], x[ok].max())]
            self.y_rng = [min(self.y_rng[0], y[ok].min()), max(self.y_rng[1], y[ok].max())]

    def line(self, x, y, colour: str, label: str = "", dash: str = "", width: float = 1.5) -> None:
        self._grow(x, y)
        self.items.append(dict(kind="line", x=np.asarray(x, float), y=np.asarray(y, float), colour=colour,
                               label=label, dash=dash, width=width))

    def points(self, x, y, colour: str, label: str = "", r: float = 1.2) -> None:
        self._grow(x, y)
        self.items.append(dict(kind="points", x=np.asarray(x, float), y=np.asarray(y, float), colour=colour,
                               label=label, r=r))

    def vline(self, x: float, colour: str, label: str = "") -> None:
        self.items.append(dict(kind="vline", x=x, colour=colour, label=label))

    def marker(self, x: float, y: float, colour: str, label: str = "") -> None:
        self._grow([x], [y])
        self.items.append(dict(kind="marker", x=x, y=y, colour=colour, label=label))

    def ellipse(self, mean: np.ndarray, cov: np.ndarray, colour: str, label: str = "", k: float = 2.4477) -> None:
        """The k-sigma ellipse of a 2-D Gaussian (k = 2.4477: 95 %)."""
        vals, vecs = np.linalg.eigh(np.asarray(cov, float))
        t = np.linspace(0, 2 * math.pi, 80)
        circle = np.sqrt(np.maximum(vals, 0))[:, None] * np.vstack([np.cos(t), np.sin(t)])
        pts = np.asarray(mean, float)[:, None] + k * vecs @ circle
        self.line(pts[0], pts[1], colour, label)

    def svg(self) -> str:
        L, R, T, B = 64, 16, 28, 44
        (x0, x1), (y0, y1) = self.x_rng, self.y_rng
        if not math.isfinite(x0):
            return f"<p>{html.escape(self.title)}: no data</p>"
        px, py = 0.04 * (x1 - x0 or abs(x0) or 1), 0.06 * (y1 - y0 or abs(y0) or 1)
        x0, x1, y0, y1 = x0 - px, x1 + px, y0 - py, y1 + py
        W, H = self.w - L - R, self.h - T - B
        X = lambda v: L + (np.asarray(v) - x0) / (x1 - x0) * W  # noqa: E731
        Y = lambda v: T + (y1 - np.asarray(v)) / (y1 - y0) * H  # noqa: E731
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.w}" height="{self.h}" '
               'font-family="sans-serif" font-size="11">',
               f'<text x="{self.w / 2}" y="16" text-anchor="middle" font-size="13">{html.escape(self.title)}</text>',
               f'<rect x="{L}" y="{T}" width="{W}" height="{H}" fill="none" stroke="#999"/>']
        for v in _ticks(x0, x1):
            out.append(f'<line x1="{X(v):.1f}" x2="{X(v):.1f}" y1="{T + H}" y2="{T + H + 4}" stroke="#999"/>'
                       f'<text x="{X(v):.1f}" y="{T + H + 15}" text-anchor="middle">{v:.4g}</text>')
        for v in _ticks(y0, y1):
            out.append(f'<line x1="{L - 4}" x2="{L}" y1="{Y(v):.1f}" y2="{Y(v):.1f}" stroke="#999"/>'
                       f'<text x="{L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end">{v:.4g}</text>')
        out.append(f'<text x="{L + W / 2}" y="{self.h - 8}" text-anchor="middle">{html.escape(self.xlabel)}</text>'
                   f'<text x="14" y="{T + H / 2}" text-anchor="middle" transform="rotate(-90 14 {T + H / 2})">'
                   f'{html.escape(self.ylabel)}</text>')
        for it in self.items:
            c = it["colour"]
            if it["kind"] == "line":
                pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(X(it["x"]), Y(it["y"]))
                               if math.isfinite(a) and math.isfinite(b))
                dash = f' stroke-dasharray="{it["dash"]}"' if it["dash"] else ""
                out.append(f'<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="{it["width"]}"{dash}/>')
            elif it["kind"] == "points":
                out += [f'<circle cx="{a:.1f}" cy="{b:.1f}" r="{it["r"]}" fill="{c}" fill-opacity="0.5"/>'
                        for a, b in zip(X(it["x"]), Y(it["y"]))]
            elif it["kind"] == "vline":
                out.append(f'<line x1="{X(it["x"]):.1f}" x2="{X(it["x"]):.1f}" y1="{T}" y2="{T + H}" '
                           f'stroke="{c}" stroke-dasharray="4 3"/>')
            else:
                x, y = X(it["x"]), Y(it["y"])
                out.append(f'<path d="M{x - 5:.1f},{y:.1f}h10M{x:.1f},{y - 5:.1f}v10" stroke="{c}" stroke-width="2"/>')
        for i, it in enumerate([it for it in self.items if it["label"]][:8]):
            out.append(f'<rect x="{L + 8}" y="{T + 6 + 14 * i}" width="10" height="3" fill="{it["colour"]}"/>'
                       f'<text x="{L + 22}" y="{T + 10 + 14 * i}">{html.escape(it["label"])}</text>')
        out.append("</svg>")
        return "".join(out)
