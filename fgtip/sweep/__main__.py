"""python -m fgtip.sweep SPEC.toml --out DIR [--backend local|ray] [--workers N] [--address ADDR]
python -m fgtip.sweep report DIR [--bound FRAC]

Run a sweep: every case of SPEC.toml (fgtip.sweep.spec) a whole sim session on its procedural
object, on this machine's processes or as Ray tasks; DIR/results.jsonl gets one JSON line per case
as it finishes, and a rerun with the same DIR skips the cases already there. `report` writes
DIR/report/ (report.html, report.json, a PNG per pair of swept parameters) with the admissible
region read off the results as one-parameter inequalities (fgtip.sweep.report)."""
from __future__ import annotations

import os
import sys
from collections import Counter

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
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def report_main(argv: list[str]) -> int:
    from fgtip.sweep import report
    ap = OneLineParser(prog=f"python -m {PROG} report", description="the admissible region and plots of a sweep")
    ap.add_argument("dir", metavar="DIR")
    ap.add_argument("--bound", type=float, default=0.03, metavar="FRAC", help="|error| of m, z_c, mu_t (default 0.03)")
    try:
        a = ap.parse_args(argv)
        if not os.path.isfile(os.path.join(a.dir, "results.jsonl")):
            raise FgtipError(f"{a.dir}/results.jsonl: missing; run the sweep first")
        if not 0 < a.bound < 1:
            raise FgtipError(f"--bound {a.bound}: a fraction in (0, 1)")
        s = report.write(a.dir, a.bound)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"{PROG}: {a.dir}: {e}", file=sys.stderr)
        return 2
    print(f"{s['cases']} cases, {s['good']} good -> {a.dir}/report/report.html")
    for t in s["rules"]:
        print("  " + t)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["report"]:
        return report_main(argv[1:])
    from fgtip.sweep.run import done_ids, sweep
    from fgtip.sweep.spec import load_spec
    try:
        a = parser().parse_args(argv)
        if a.workers is not None and a.workers < 1:
            raise FgtipError(f"--workers {a.workers}: must be >= 1")
        spec = load_spec(a.spec)
        cases = spec.cases()
        before = len(done_ids(a.out)) if a.out else 0
        rows = sweep(cases, a.out, a.backend, a.workers, a.address, progress=not a.quiet)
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
