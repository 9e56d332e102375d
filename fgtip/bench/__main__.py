"""python -m fgtip.bench [estimator|coverage|accuracy|sim|perception|planner] [--json FILE] [--repeats N] [--seeds N]

Benchmarks print figures (and write JSON); they are not timed tests."""
from __future__ import annotations

import argparse
import json
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fgtip.bench")
    ap.add_argument("which", nargs="?", default="estimator", choices=["estimator", "coverage", "accuracy", "sim", "perception", "planner"])
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seeds", type=int, default=200, help="coverage: seeded trials per object")
    a = ap.parse_args(argv)
    if a.which == "estimator":
        from fgtip.bench import estimator
        r = estimator.run(repeats=a.repeats)
        print(estimator.report(r))
    elif a.which == "perception":
        from fgtip.bench import perception
        r = perception.run()
        print(perception.report(r))
    elif a.which == "planner":
        from fgtip.bench import planner
        r = planner.run()
        print(planner.report(r))
    elif a.which == "sim":
        from fgtip.bench import sim
        r = sim.run()
        print(sim.report(r))
    elif a.which == "accuracy":
        from fgtip.bench import accuracy
        r = accuracy.run()
        print(accuracy.report(r))
    else:
        from fgtip.bench import coverage
        r = coverage.run(a.seeds)
        print(coverage.report(r))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
