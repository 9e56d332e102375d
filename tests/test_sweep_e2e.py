"""Issue 16's smoke sweep for real: scenes/sweeps/smoke.toml's 8 sessions on processes and on a
local Ray, the same outcome per case for the same seeds, results.jsonl as the contract says (long:
16 sessions; FGTIP_FULL=1)."""
from __future__ import annotations

import json

import pytest

from fgtip.sweep.__main__ import main

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def test_the_smoke_sweep_completes_on_both_backends_with_the_same_outcomes(tmp_path):
    out = {}
    for backend in ("local", "ray"):
        d = tmp_path / backend
        assert main(["scenes/sweeps/smoke.toml", "--out", str(d), "--backend", backend, "--workers", "2", "--quiet"]) == 0
        rows = [json.loads(x) for x in (d / "results.jsonl").read_text().splitlines()]
        assert len(rows) == 8
        for r in rows:
            assert {"params", "outcome", "errors", "wall_s"} <= set(r) and r["outcome"] != "fault", r
        out[backend] = {r["id"]: r["outcome"] for r in rows}
    assert out["local"] == out["ray"]
    # resumable: the same --out again runs nothing
    assert main(["scenes/sweeps/smoke.toml", "--out", str(tmp_path / "local"), "--quiet"]) == 0
    assert len((tmp_path / "local" / "results.jsonl").read_text().splitlines()) == 8
