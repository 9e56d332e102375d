"""The session bench's bar (`python -m fgtip.bench session --check`), judged on made-up runs."""
import copy

import pytest

from fgtip.bench.session import misses

pytestmark = pytest.mark.unit


def _run() -> dict:
    row = {"status": "complete", "trials": 10, "trials_complete": 10, "max_trial_yaw_drift_deg": 0.4,
           "fused": {k: {"rel_err": 0.01} for k in ("m", "z_c", "mu_t")}}
    return {"objects": {"box": copy.deepcopy(row), "flashlight": copy.deepcopy(row)}, "coverage_95": 0.95}


def test_a_run_that_meets_the_bar_has_no_miss():
    assert misses(_run()) == []


@pytest.mark.parametrize("spoil,named", [
    (lambda r: r["objects"]["box"].update(trials_complete=9, status="incomplete"), "box: 9/10"),
    (lambda r: r["objects"]["box"]["fused"]["z_c"].update(rel_err=-0.031), "box: z_c -3.10 %"),
    (lambda r: r["objects"]["box"]["fused"].update(mu_t=None), "box: mu_t not identified"),
    (lambda r: r["objects"]["flashlight"].update(max_trial_yaw_drift_deg=2.5), "flashlight: yaw drift 2.5"),
    (lambda r: r.update(coverage_95=0.89), "coverage"),
])
def test_each_miss_is_named(spoil, named):
    r = _run()
    spoil(r)
    found = misses(r)
    assert len(found) == 1 and found[0].startswith(named), found
