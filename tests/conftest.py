import os

import pytest

FULL = os.environ.get("FGTIP_FULL") == "1"
TIERS = ("unit", "sim", "e2e")


def pytest_collection_modifyitems(config, items):
    for item in items:
        tiers = sorted({m.name for m in item.iter_markers() if m.name in TIERS})
        if len(tiers) != 1:
            raise pytest.UsageError(f"{item.nodeid}: expected one tier marker of {TIERS}, has {tiers}")
    if FULL:
        return
    skip = pytest.mark.skip(reason="long run: set FGTIP_FULL=1")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
