"""Parsing of the MEAN[,SD] options shared by the command-line tools."""
from __future__ import annotations

import math

from core.errors import FgtipError


def mean_sd(option: str, text: str | None, positive: bool = True) -> tuple[float, ...] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise FgtipError(f"{option}: expected MEAN[,SD] in metres, got {text!r}") from None
    if len(vals) not in (1, 2) or not all(math.isfinite(v) for v in vals):
        raise FgtipError(f"{option}: expected MEAN[,SD] in metres, got {text!r}")
    if positive and vals[0] <= 0:
        raise FgtipError(f"{option}: MEAN must be > 0, got {vals[0]:g}")
    if len(vals) == 2 and vals[1] < 0:
        raise FgtipError(f"{option}: SD must be >= 0, got {vals[1]:g}")
    return vals
