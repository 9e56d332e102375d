import os

import pytest

from tests.helpers import load_json, make_dir, run_cli

pytestmark = pytest.mark.e2e

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def obj_dir(tmp_path_factory):
    return make_dir(tmp_path_factory.mktemp("obj"), obj="heart", n_trials=2, gz=True)


def test_estimate_writes_the_report_schema(obj_dir, tmp_path):
    out = tmp_path / "r.json"
    p = run_cli("-m", "fgtip.estimate", obj_dir, "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "95 % interval" in p.stdout and "rel err" in p.stdout
    rep = load_json(out)
    assert rep["schema"] == "fgtip.report/1" and rep["driver"] == "offline" and rep["object"] == "heart"
    for k in ("m", "z_c", "x_c", "mu_t", "theta_star"):
        e = rep["estimates"][k]
        assert set(e) >= {"mean", "sd", "ci95", "unit"} and e["ci95"][0] < e["mean"] < e["ci95"][1]
    cov = rep["covariance"]
    assert cov["names"] == ["m", "x_c", "z_c", "mu_t"] and len(cov["matrix"]) == 4
    assert rep["x_c_source"] == "prior" and "x_c prior" in rep["identifiability"]
    assert [t["index"] for t in rep["trials"]] == [1, 2]
    for t in rep["trials"]:
        assert t["status"] == "ok" and t["estimates"]["m"]["mean"] > 0
        assert t["press_attempts"][0]["outcome"] == "tipped" and t["press_attempts"][0]["press_N"] == pytest.approx(6.0, rel=0.02)
        assert 0 < t["max_tilt_rad"] < rep["estimates"]["theta_star"]["mean"] and t["duration_s"] > 5
    assert rep["ground_truth"]["m"] == pytest.approx(0.239) and isinstance(rep["warnings"], list)


def test_options_override_meta(obj_dir, tmp_path):
    out = tmp_path / "r.json"
    p = run_cli("-m", "fgtip.estimate", obj_dir, "--out", str(out), "--x-c", "0.0458")
    assert p.returncode == 0, p.stderr
    rep = load_json(out)
    assert rep["x_c_source"] == "given"
    assert rep["estimates"]["x_c"]["sd"] == pytest.approx(2e-3)  # never exact: the given-SD default (2 mm)
    p = run_cli("-m", "fgtip.estimate", obj_dir, "--out", str(out), "--x-c", "0.05,0.002")
    rep = load_json(out)
    assert (rep["estimates"]["x_c"]["mean"] == pytest.approx(0.05, abs=1e-9)
            and rep["estimates"]["x_c"]["sd"] == pytest.approx(0.002))


def test_several_dirs_and_default_out(tmp_path):
    a = make_dir(tmp_path / "a", obj="box")
    b = make_dir(tmp_path / "b", obj="flashlight")
    p = run_cli("-m", "fgtip.estimate", a, b, "--quiet")
    assert p.returncode == 0, p.stderr
    assert load_json(os.path.join(a, "report.json"))["object"] == "box"
    assert load_json(os.path.join(b, "report.json"))["object"] == "flashlight"


def test_main_job_example_runs(tmp_path):
    p = run_cli("-m", "fgtip.example", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    rep = load_json(tmp_path / "box" / "report.json")
    assert abs(rep["estimates"]["m"]["mean"] - 0.676) < 3 * rep["estimates"]["m"]["sd"]


def test_synth_cli_two_edges(tmp_path):
    p = run_cli("-m", "fgtip.synth", "box", "--out", str(tmp_path / "d"), "--trials", "2", "--edges", "both",
                "--x-c-sd", "none", "--width-sd", "0.0005")
    assert p.returncode == 0, p.stderr
    p = run_cli("-m", "fgtip.estimate", str(tmp_path / "d"), "--quiet")
    assert p.returncode == 0, p.stderr
    rep = load_json(tmp_path / "d" / "report.json")
    assert rep["x_c_source"] == "two_pivots" and {t["edge"] for t in rep["trials"]} == {"near", "far"}
