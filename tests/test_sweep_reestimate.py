"""fgtip.sweep reestimate: a sweep's recorded sessions estimated again with other settings."""
import dataclasses
import json
import os

import pytest

from fgtip.settings import EstimatorSettings
from fgtip.sweep.reestimate import reestimate
from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.objects import OBJECTS
from tests.helpers import FAST, run_cli

pytestmark = pytest.mark.unit

RHO = 0.003


def fake_sweep(root) -> str:
    """A sweep directory with one recorded case (a rounded-edge box's two edges) and one case whose
    session was never kept; its rows say what a sharp estimate said (placeholders)."""
    src = str(root / "src")
    obj = dataclasses.replace(OBJECTS["box"], edge_radius=RHO)
    ds = synthesize(obj, n_trials=2, seed=3, spec=FAST, edges=("near", "far"), x_c_prior_sd=None, width_sd=5e-4,
                    prior_error=False)
    write_dataset(ds, os.path.join(src, "cases", "a", "session"))
    row = {"id": "a", "object": "a", "policy": "paper", "outcome": "complete", "attempts": 7, "params": {"fillet_mm": 1e3 * RHO},
           "errors": {"m": -0.05, "z_c": 0.05, "x_c": 0.0, "mu_t": 0.05}, "covered": {"m": False}}
    lost = dict(row, id="b", object="b")
    with open(os.path.join(src, "results.jsonl"), "w") as f:
        f.write(json.dumps(row) + "\n" + json.dumps(lost) + "\n")
    return src


def test_rows_take_the_new_estimate_and_keep_the_session_s_outcome(tmp_path):
    src = fake_sweep(tmp_path)
    rows = {r["id"]: r for r in reestimate(src, str(tmp_path / "out"), EstimatorSettings(edge_radius_range_m=(RHO, RHO)),
                                           workers=1, progress=False)}
    a = rows["a"]
    assert max(abs(a["errors"][k]) for k in ("m", "z_c", "mu_t")) < 0.003
    assert a["covered"]["m"] is True and a["outcome"] == "complete" and a["attempts"] == 7
    assert a["reestimated"]["settings"] == {"edge_radius_range_m": (RHO, RHO)}
    assert rows["b"]["reestimated"]["skipped"] and rows["b"]["errors"]["m"] == -0.05


def test_a_rerun_skips_the_rows_already_there(tmp_path):
    src = fake_sweep(tmp_path)
    out = str(tmp_path / "out")
    reestimate(src, out, EstimatorSettings(), workers=1, progress=False)
    assert reestimate(src, out, EstimatorSettings(), workers=1, progress=False) == []
    with open(os.path.join(out, "results.jsonl")) as f:
        assert len(f.readlines()) == 2


@pytest.mark.parametrize("args,what", [(["--edge-radius", "2,1"], "--edge-radius"), (["--workers", "0"], "--workers")])
def test_bad_input_is_one_line(tmp_path, args, what):
    src = fake_sweep(tmp_path)
    p = run_cli("-m", "fgtip.sweep", "reestimate", src, "--out", str(tmp_path / "o"), *args)
    assert p.returncode == 2 and what in p.stderr and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_each_case_can_take_its_own_rounding_from_a_parameter(tmp_path):
    src = fake_sweep(tmp_path)
    rows = {r["id"]: r for r in reestimate(src, str(tmp_path / "out"), EstimatorSettings(), workers=1, progress=False,
                                           edge_param="fillet_mm")}
    assert max(abs(rows["a"]["errors"][k]) for k in ("m", "z_c", "mu_t")) < 0.003
    assert rows["a"]["reestimated"]["settings"]["edge_radius_range_m"] == pytest.approx((RHO, RHO))
