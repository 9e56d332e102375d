"""fgtip.sweep on Ray (a local instance): the same cases as on processes, to the same outcomes,
with the stand-in case function of tests/test_sweep.py (the real sessions: tests/test_sweep_e2e.py)."""
from __future__ import annotations

import pytest

from fgtip.sweep.run import sweep
from fgtip.sweep.spec import load_spec
from tests.test_sweep import fake_case

pytestmark = pytest.mark.sim


def test_ray_runs_the_same_cases_to_the_same_outcomes(tmp_path):
    cases = load_spec("scenes/sweeps/smoke.toml").cases()
    local = sweep(cases, str(tmp_path / "local"), "local", 2, case_fn=fake_case, progress=False)
    on_ray = sweep(cases, str(tmp_path / "ray"), "ray", 2, case_fn=fake_case, progress=False)
    assert len(local) == 8 and {r["id"]: r["outcome"] for r in local} == {r["id"]: r["outcome"] for r in on_ray}
    assert sum(r["outcome"] == "fault" for r in on_ray) == 2  # the crashing cases, recorded, the sweep not stopped
