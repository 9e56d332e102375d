import os

import pytest

FULL = os.environ.get("FGTIP_FULL") == "1"
BENCH = os.environ.get("FGTIP_BENCH") == "1"
TIERS = ("unit", "sim", "e2e")


def pytest_collection_modifyitems(config, items):
    for item in items:
        tiers = sorted({m.name for m in item.iter_markers() if m.name in TIERS})
        if len(tiers) != 1:
            raise pytest.UsageError(f"{item.nodeid}: expected one tier marker of {TIERS}, has {tiers}")
    skip_bench = pytest.mark.skip(reason="a bench's whole run: set FGTIP_BENCH=1")
    skip_slow = pytest.mark.skip(reason="long run: set FGTIP_FULL=1")
    for item in items:
        if "bench" in item.keywords and not BENCH:
            item.add_marker(skip_bench)
        elif "slow" in item.keywords and not FULL:
            item.add_marker(skip_slow)
