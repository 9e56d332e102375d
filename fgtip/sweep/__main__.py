"""python -m fgtip.sweep SPEC.toml --out DIR [--backend local|ray] [--workers N] [--address ADDR] [--retry-faults]
    [--edge-inset LO[,HI]]
python -m fgtip.sweep report DIR [--bound FRAC] [--level FRAC]
python -m fgtip.sweep relabel DIR
python -m fgtip.sweep reestimate SRC --out DIR [--edge-radius LO[,HI] | --edge-radius-param NAME] [--contact-margin M]
    [--edge-inset LO[,HI]]

Run a sweep: every case of SPEC.toml (fgtip.sweep.spec) a whole sim session on its procedural
object, on this machine's processes or as Ray tasks; DIR/results.jsonl gets one JSON line per case
as it finishes, and a rerun with the same DIR skips the cases already there. `report` writes
DIR/report/ (report.html, report.json, a PNG per pair of swept parameters) with the admissible
region read off the results (fgtip.sweep.report) and, for a sweep of both policies, their table;
`relabel` gives each case its outcome again from its report.json by this version's rules;
`reestimate` estimates a sweep's recorded sessions again with other estimator settings
(fgtip.sweep.reestimate)."""
from __future__ import annotations

import os
import sys
from collections import Counter
from dataclasses import replace

from core.cli import OneLineParser
from core.errors import FgtipError

PROG = "fgtip.sweep"


def parser() -> OneLineParser:
    ap = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[1])
    ap.add_argument("spec", metavar="SPEC.toml")
    ap.add_argument("--out", required=True, metavar="DIR", help="results.jsonl and each case's session go here")
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--workers", type=int, metavar="N", help="processes (local) or CPUs (a local Ray); default all cores")
    ap.add_argument("--address", metavar="ADDR", help="ray: a running cluster's address (default: start one here)")
    ap.add_argument("--retry-faults", action="store_true", help="run again the cases whose last row is a fault "
                    "(their new rows stand over the old)")
    ap.add_argument("--edge-inset", metavar="LO[,HI]",
                    help="every session's estimator told its objects' tipping edges are set in this far [m] from the "
                         "side faces (a fixed edge: fgtip.estimate --edge-inset); recorded in each row")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def report_main(argv: list[str]) -> int:
    from fgtip.sweep import report
    ap = OneLineParser(prog=f"python -m {PROG} report", description="the admissible region and plots of a sweep")
    ap.add_argument("dir", metavar="DIR")
    ap.add_argument("--bound", type=float, default=0.03, metavar="FRAC", help="|error| of m, z_c, mu_t (default 0.03)")
    ap.add_argument("--level", type=float, default=0.95, metavar="FRAC",
                    help="the share of cases inside a rule that must meet it (default 0.95)")
    try:
        a = ap.parse_args(argv)
        if not os.path.isfile(os.path.join(a.dir, "results.jsonl")):
            raise FgtipError(f"{a.dir}/results.jsonl: missing; run the sweep first")
        for name, v in (("--bound", a.bound), ("--level", a.level)):
            if not 0 < v < 1:
                raise FgtipError(f"{name} {v}: a fraction in (0, 1)")
        s = report.write(a.dir, a.bound, a.level)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"{PROG}: {a.dir}: {e}", file=sys.stderr)
        return 2
    print(f"{s['cases']} cases, {s['good']} good -> {a.dir}/report/report.html")
    print("  region: " + (s["region"] or f"no box with {100 * s['level']:.0f} % good cases"))
    for t in s["rules"]:
        print("  " + t)
    if s.get("reach"):
        a = s["reach"]
        print(f"  reach: {a['complete']} of {a['cells']} cells complete, {a['complete_m2']:.3f} m^2")
    return 0


def relabel_main(argv: list[str]) -> int:
    from fgtip.sweep.run import relabel
    ap = OneLineParser(prog=f"python -m {PROG} relabel", description="each case's outcome again from its report.json")
    ap.add_argument("dir", metavar="DIR")
    try:
        a = ap.parse_args(argv)
        if not os.path.isfile(os.path.join(a.dir, "results.jsonl")):
            raise FgtipError(f"{a.dir}/results.jsonl: missing; run the sweep first")
        changed = relabel(a.dir)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    tally = Counter(changed.values())
    print(f"{len(changed)} outcomes changed" + "".join(f"; {o} -> {n}: {k}" for (o, n), k in sorted(tally.items())))
    return 0


def reestimate_main(argv: list[str]) -> int:
    import dataclasses

    from core.cli import add_edge_arguments, edge_options
    from fgtip.settings import EstimatorSettings
    from fgtip.sweep.reestimate import reestimate
    ap = OneLineParser(prog=f"python -m {PROG} reestimate",
                       description="a sweep's recorded sessions estimated again offline with other settings")
    ap.add_argument("dir", metavar="SRC")
    ap.add_argument("--out", required=True, metavar="DIR")
    add_edge_arguments(ap)
    ap.add_argument("--edge-radius-param", metavar="NAME",
                    help="each case's rounding from its parameter NAME [mm], plus the margin: the object's own, "
                         "as a user who measured it would give it (instead of --edge-radius)")
    ap.add_argument("--workers", type=int, metavar="N", help="processes (default all cores)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    try:
        a = ap.parse_args(argv)
        if not os.path.isfile(os.path.join(a.dir, "results.jsonl")):
            raise FgtipError(f"{a.dir}/results.jsonl: missing; run the sweep first")
        if os.path.abspath(a.dir) == os.path.abspath(a.out):
            raise FgtipError(f"--out {a.out}: must not be the source sweep")
        if a.workers is not None and a.workers < 1:
            raise FgtipError(f"--workers {a.workers}: must be >= 1")
        settings = dataclasses.replace(EstimatorSettings(), **edge_options(a.edge_radius, a.contact_margin, a.edge_inset))
        if a.edge_radius_param is not None:
            if a.edge_radius is not None:
                raise FgtipError("--edge-radius-param: give it or --edge-radius, not both")
            _check_param(a.dir, a.edge_radius_param)
        rows = reestimate(a.dir, a.out, settings, a.workers, progress=not a.quiet, edge_param=a.edge_radius_param)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{PROG}: --out {a.out}: {e.strerror}", file=sys.stderr)
        return 2
    failed = sum(1 for r in rows if "error" in r["reestimated"])
    print(f"{len(rows)} rows estimated again ({failed} could not be) -> {a.out}/results.jsonl")
    return 0


def _check_param(src: str, name: str) -> None:
    from fgtip.sweep.run import latest
    for r in latest(src).values():
        v = (r.get("params") or {}).get(name)
        if not isinstance(v, (int, float)) or not v >= 0:
            raise FgtipError(f"--edge-radius-param {name}: row {r['id']} has no length >= 0 there ({v!r})")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["report"]:
        return report_main(argv[1:])
    if argv[:1] == ["reestimate"]:
        return reestimate_main(argv[1:])
    if argv[:1] == ["relabel"]:
        return relabel_main(argv[1:])
    from fgtip.sweep.run import done_ids, sweep
    from fgtip.sweep.spec import load_spec
    try:
        a = parser().parse_args(argv)
        if a.workers is not None and a.workers < 1:
            raise FgtipError(f"--workers {a.workers}: must be >= 1")
        spec = load_spec(a.spec)
        cases = spec.cases()
        if a.edge_inset is not None:
            from core.cli import length_range
            inset = length_range("--edge-inset", a.edge_inset)
            cases = [replace(c, estimator={"edge_inset_range_m": inset}) for c in cases]
        ids = {c.id for c in cases}
        before = len(done_ids(a.out, a.retry_faults) & ids)
        rows = sweep(cases, a.out, a.backend, a.workers, a.address, progress=not a.quiet, retry_faults=a.retry_faults)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{PROG}: --out {a.out}: {e.strerror}", file=sys.stderr)
        return 2
    counts = Counter(r["outcome"] for r in rows)
    tally = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    print(f"{len(cases)} cases: {before} already done, {len(rows)} run ({tally}) -> {a.out}/results.jsonl")
    return 0


if __name__ == "__main__":
    sys.exit(main())
