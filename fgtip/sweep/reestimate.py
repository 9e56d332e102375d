"""A sweep's recorded sessions estimated again, offline, with other estimator settings.

Each row of SRC/results.jsonl whose case kept its session (SRC/cases/<id>/session) is estimated
from the recording as `python -m fgtip.estimate` would, and written to OUT/results.jsonl with its
errors and coverage replaced and `reestimated` naming the settings; everything else of the row
(the outcome, attempts, press) is the session's as executed. A session that ran with a streaming
stop decided by the live estimate keeps the recording that estimate made: this judges an
estimator on the same data, it does not execute sessions with it. Rows are written as they
finish; a rerun with the same OUT skips those already there. Local processes
(ProcessPoolExecutor), as the sweep's local backend."""
from __future__ import annotations

import dataclasses
import os
import time

from fgtip.settings import EstimatorSettings
from fgtip.sweep.run import _progress, append, estimate_fields, latest


def reestimate_row(row: dict, src: str, settings: EstimatorSettings, edge_param: str | None = None) -> dict:
    """One row again from its case's recording; never raises (a failure is noted in the row).
    edge_param: the case's parameter [mm] that gives its object's edge rounding, as a user who
    measured it would (plus the contact margin)."""
    from core.trial.reader import read_trial_set
    from fgtip.estimator import estimate
    from fgtip.report import build_report
    if edge_param is not None:
        rho = settings.contact_margin_m + 1e-3 * float(row["params"][edge_param])
        settings = dataclasses.replace(settings, edge_radius_range_m=(rho, rho))
    out = dict(row, reestimated={"from": src, "settings": _changed(settings)})
    out.pop("estimator", None)  # the session's; this row's estimate is reestimated's
    d = os.path.join(src, "cases", row["id"], "session")
    if not os.path.isfile(os.path.join(d, "meta.json")) or row.get("errors") is None:
        out["reestimated"]["skipped"] = "no recorded estimate"
        return out
    if not any(v is not None for v in row["errors"].values()):
        out["reestimated"]["skipped"] = "the session had no estimate"
        return out
    t0 = time.perf_counter()
    try:
        ts = read_trial_set(d)
        res = estimate(ts, settings, per_trial=False)
        if res.fused is None:
            raise ValueError("; ".join(r for _, r in res.rejected) or "no usable trial")
        out.update(estimate_fields(build_report(res, ts)))
    except Exception as e:  # noqa: BLE001 - one recording that cannot be estimated does not stop the rest
        out.update(errors={k: None for k in row["errors"]}, covered={k: None for k in row.get("covered", {})})
        out["reestimated"]["error"] = f"{type(e).__name__}: {e}"
    out["reestimated"]["wall_s"] = time.perf_counter() - t0
    return out


def _changed(settings: EstimatorSettings) -> dict:
    default = EstimatorSettings()
    return {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)
            if getattr(settings, f.name) != getattr(default, f.name)}


def reestimate(src: str, out: str, settings: EstimatorSettings, workers: int | None = None,
               progress: bool = True, edge_param: str | None = None) -> list[dict]:
    """The rows of src not yet in out, estimated again; returns the new rows."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    os.makedirs(out, exist_ok=True)
    have = set(latest(out))
    todo = [r for r in latest(src).values() if r["id"] not in have]
    rows, t0 = [], time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as ex:
        futs = [ex.submit(reestimate_row, r, src, settings, edge_param) for r in todo]
        for f in as_completed(futs):
            row = f.result()
            append(out, row)
            rows.append(row)
            if progress:
                _progress(len(rows), len(todo), t0)
    return rows
