"""python -m fgtip.sweep SPEC.toml --out DIR [--backend local|ray] [--workers N] [--address ADDR]

Run a sweep: every case of SPEC.toml (fgtip.sweep.spec) a whole sim session on its procedural
object, on this machine's processes or as Ray tasks; DIR/results.jsonl gets one JSON line per case
as it finishes, and a rerun with the same DIR skips the cases already there."""
from __future__ import annotations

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


def main(argv: list[str] | None = None) -> int:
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
