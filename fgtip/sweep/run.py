"""Running a sweep's cases: each a whole sim session (perceive, push, press-and-pull, estimate) on
its object, on local processes or as Ray tasks, with the same case function either way; each
result appended to results.jsonl as it arrives, the cases already there skipped (resumable).

The local backend is the standard library's ProcessPoolExecutor and the Ray one is Ray's own task
scheduling (`ray.init()` locally, `address=` for a cluster): no scheduler of fgtip's. A case that
raises, or whose worker dies, is recorded as outcome "fault" with the error, and the sweep goes on."""
from __future__ import annotations

import json
import os
import sys
import time
import traceback

from core.errors import FgtipError
from fgtip.sweep.spec import Case

RESULTS = "results.jsonl"
PARAMS = ("m", "z_c", "x_c", "mu_t")


def outcome(rep: dict) -> str:
    """A session's report in one word: complete | fault (an internal error) | unreachable | roll |
    finger_slip | table_slide | no_tip | no_slide | lost | failed (in that order of precedence)."""
    s = rep.get("session", {})
    if s.get("status") == "complete":
        return "complete"
    why = " ".join(s.get("why", [])).lower()
    if "internal error" in why:
        return "fault"  # fgtip's own exception, not the method's outcome: left out of the rates, rerun by --retry-faults
    m1 = (s.get("mode1") or {}).get("result", "")
    attempts = [a.get("outcome") for t in rep.get("trials", []) for a in t.get("press_attempts", [])]
    if m1 == "unreachable" or "cannot be reached" in why or "within reach" in why or "cannot be served" in why:
        return "unreachable"
    if "yaw" in why or "roll" in why or "swirl" in why:
        return "roll"
    if attempts and attempts[-1] == "finger_slipped":
        return "finger_slip"
    if attempts and attempts[-1] == "table_slid":
        return "table_slide"
    if ("no press-and-pull tipped" in why or "no press within the limits" in why or "beyond the limit" in why
            or "no press candidates" in why):
        return "no_tip"
    if "mode 1 did not slide" in why:
        return "no_slide"
    if "perception" in why or "no cluster" in why or "into view" in why:
        return "lost"  # vision lost the object: it fell, rolled away or left the cameras' view
    return "failed"


def run_case(case: Case, out: str) -> dict:
    """One case, its session under out/<id>; never raises (a fault is a result)."""
    from fgtip.sweep.objects import write_urdf
    from scenes.objects import ObjectError
    t0 = time.perf_counter()
    row = _head(case)
    d = os.path.join(out, "cases", case.id)
    try:
        _set_aside(os.path.join(d, "session"))
        urdf = write_urdf(case.params, d)
        rep = _session(urdf, case, os.path.join(d, "session"))
        row["outcome"] = outcome(rep)
        row["why"] = rep.get("session", {}).get("why", [])
        row.update(estimate_fields(rep))
        if (rep.get("ground_truth") or {}).get("z_c") is not None:  # above the table, as judged
            row["truth"] = {**row["truth"], "z_c": rep["ground_truth"]["z_c"]}
        att = [a for t in rep.get("trials", []) for a in t.get("press_attempts", [])]
        row["attempts"] = len(att)
        row["edges"] = len(rep.get("trials", []))
        row["press_N"] = max((a.get("press_N", 0.0) for a in att), default=None)
        row["press_total_N"] = sum(a.get("press_N", 0.0) for a in att)
        row["violations"] = sum(t.get("limit_violations", 0) for t in rep.get("trials", []))
    except ObjectError as e:  # the sim cell refused the pose: the arm cannot reach it there
        if "out of its reach" not in str(e) and "inside its footprint" not in str(e):
            row.update(outcome="fault", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(limit=4))
        else:
            row.update(outcome="unreachable", why=[str(e)], errors={k: None for k in PARAMS}, attempts=0)
    except Exception as e:  # noqa: BLE001 - a sweep records any failure of a case and goes on
        row.update(outcome="fault", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(limit=4))
    row["wall_s"] = time.perf_counter() - t0
    return row


def estimate_fields(rep: dict) -> dict:
    """A report's relative errors and whether each 95 % interval holds the truth, by parameter."""
    est, gt = rep.get("estimates") or {}, rep.get("ground_truth") or {}
    return {"errors": {k: ((est[k]["mean"] - gt[k]) / gt[k] if (est.get(k) or {}).get("mean") is not None and gt.get(k)
                           else None) for k in PARAMS},
            "covered": {k: (est[k]["ci95"][0] <= gt[k] <= est[k]["ci95"][1] if (est.get(k) or {}).get("ci95") and k in gt
                            else None) for k in PARAMS}}


def _session(urdf: str, case: Case, out: str) -> dict:
    from dataclasses import replace

    from core.cli import quiet_native_stderr
    from drivers.sim.world import WorldSettings
    from fgtip.session.execute import execute
    from fgtip.session.runner import SessionSettings
    from fgtip.session.sim_rig import SimRig
    from fgtip.session.trial_dir import SessionDirectory
    from fgtip.settings import EstimatorSettings
    with quiet_native_stderr():
        rig = SimRig(urdf, case.params.pose(), seed=case.seed,
                     world=replace(WorldSettings(), finger_friction=case.params.mu_f))
        settings = SessionSettings(trials=case.trials, seed=case.seed, policy=case.policy,
                                   estimator=replace(EstimatorSettings(), **case.estimator))
        try:
            rep, _ = execute(rig, SessionDirectory(out), settings, record=False)
        finally:
            rig.close()
    return rep


def relabel(out: str) -> dict[str, tuple[str, str]]:
    """Each row's outcome again from its case's report.json by this version's `outcome` (for a
    sweep run before the one-word outcomes changed); results.jsonl rewritten, the old one kept as
    results.jsonl.before-relabel. Returns {id: (old, new)} of the rows that changed. Not while a
    sweep is appending to out."""
    path = os.path.join(out, RESULTS)
    rows = list(latest(out).values())
    changed = {}
    for r in rows:
        rep_path = os.path.join(out, "cases", r["id"], "session", "report.json")
        if r.get("outcome") == "fault" or not os.path.exists(rep_path):
            continue
        with open(rep_path) as f:
            new = outcome(json.load(f))
        if new != r["outcome"]:
            changed[r["id"]] = (r["outcome"], new)
            r["outcome"] = new
    if changed:
        if not os.path.exists(path + ".before-relabel"):  # a second relabel keeps the original
            os.replace(path, path + ".before-relabel")
        with open(path + ".tmp", "w") as f:
            f.write("".join(json.dumps(r) + "\n" for r in rows))
        os.replace(path + ".tmp", path)
    return changed


def _set_aside(session: str) -> None:
    """A session directory left by a run killed in this case (its row never written) is kept as
    session.interrupted (the one before it replaced), so the case runs again in a new one."""
    if os.path.exists(session):
        import shutil
        old = session + ".interrupted"
        if os.path.exists(old):
            shutil.rmtree(old)
        os.replace(session, old)


def done_ids(out: str, retry_faults: bool = False) -> set[str]:
    """The cases results.jsonl already holds (a line cut short by a kill is not one); with
    retry_faults, not those whose last row is a fault."""
    return {i for i, r in latest(out).items() if not (retry_faults and r.get("outcome") == "fault")}


def latest(out: str) -> dict[str, dict]:
    """Each case's last row in results.jsonl (a retried fault's new row stands over the old)."""
    path = os.path.join(out, RESULTS)
    rows: dict[str, dict] = {}
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                try:
                    r = json.loads(line)
                    rows[r["id"]] = r
                except (ValueError, KeyError, TypeError):
                    continue  # a line cut short by a kill
    return rows


def append(out: str, row: dict) -> None:
    with open(os.path.join(out, RESULTS), "a") as f:
        f.write(json.dumps(row) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _progress(done: int, total: int, t0: float, stream=sys.stderr) -> None:
    el = time.perf_counter() - t0
    left = el / done * (total - done) if done else float("nan")
    bar = "#" * int(30 * done / max(total, 1))
    stream.write(f"\r[{bar:<30}] {done}/{total} cases, {el / 60:.1f} min, ~{left / 60:.1f} min left ")
    stream.flush()


def sweep(cases: list[Case], out: str, backend: str = "local", workers: int | None = None, address: str | None = None,
          case_fn=run_case, progress: bool = True, retry_faults: bool = False) -> list[dict]:
    """Run the cases results.jsonl in out does not hold yet (retry_faults: and those that were
    faults); returns the new rows (in the order they finished). case_fn(case, out) -> row:
    run_case, or a stand-in in tests."""
    os.makedirs(out, exist_ok=True)
    have = done_ids(out, retry_faults)
    rows_there = latest(out)
    for c in cases:  # a rerun resumes one sweep: the same estimator settings, or another --out
        if c.id in rows_there and rows_there[c.id].get("estimator", {}) != json.loads(json.dumps(c.estimator)):
            raise FgtipError(f"--out {out}: case {c.id} was run with estimator {rows_there[c.id].get('estimator', {})}, "
                             f"this run asks for {c.estimator}: give another --out")
    todo = [c for c in cases if c.id not in have]
    rows, t0 = [], time.perf_counter()

    def got(row):
        append(out, row)
        rows.append(row)
        if progress:
            _progress(len(rows), len(todo), t0)
    if backend == "local":
        from concurrent.futures import ProcessPoolExecutor, as_completed

        from core.cli import quiet_native_stderr
        with quiet_native_stderr():  # pybullet's build-time line, once here rather than in every worker
            import pybullet  # noqa: F401
        from concurrent.futures.process import BrokenProcessPool
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as ex:
            futs = {ex.submit(case_fn, c, out): c for c in todo}
            for f in as_completed(futs):
                try:
                    got(f.result())
                except (BrokenProcessPool, Exception) as e:  # noqa: BLE001 - a dead worker is a fault
                    got(_fault(futs[f], e))
    elif backend == "ray":
        import ray
        started = not ray.is_initialized()
        if started:
            ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False,
                     log_to_driver=False)
        try:
            task = ray.remote(max_retries=0)(case_fn)
            pending = {task.remote(c, out): c for c in todo}
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                c = pending.pop(ready[0])
                try:
                    got(ray.get(ready[0]))
                except Exception as e:  # noqa: BLE001 - a worker that died is a fault
                    got(_fault(c, e))
        finally:
            if started:
                ray.shutdown()
    else:
        raise ValueError(f"backend {backend!r}: local or ray")
    if progress and todo:
        sys.stderr.write("\n")
    return rows


def _fault(case: Case, e: BaseException) -> dict:
    return {**_head(case), "outcome": "fault", "error": f"{type(e).__name__}: {e}", "wall_s": None}


def _head(case: Case) -> dict:
    """What every row of a case starts with, whatever became of it."""
    row = {"id": case.id, "object": case.object or case.id, "policy": case.policy, "params": case.params.as_dict(),
           "seed": case.seed, "trials": case.trials, "truth": case.params.truth()}
    if case.estimator:
        row["estimator"] = dict(case.estimator)
    return row
