"""The benchmark runs and writes its figures (not a timed test: the numbers are not asserted)."""
import pytest

from tests.helpers import load_json, run_cli

pytestmark = pytest.mark.e2e


def test_estimator_bench_writes_its_json(tmp_path):
    out = tmp_path / "b.json"
    p = run_cli("-m", "fgtip.bench", "estimator", "--repeats", "1", "--json", str(out))
    assert p.returncode == 0, p.stderr
    r = load_json(out)
    assert {"posterior_s", "scipy_point_fit_s", "ratio", "stream_chunk_ms", "samples"} <= set(r)
    assert r["samples"] == 15000 and r["ratio"] > 0 and r["stream_chunk_ms"] > 0
    m_post, m_fit, m_fit_analytic = r["agreement"]["m"]
    assert abs(m_post - m_fit) / m_post < 1e-3 and abs(m_fit - m_fit_analytic) / m_fit < 1e-4  # same model, same optimum
    assert "ratio posterior / point fit" in p.stdout


def test_planner_bench_writes_the_issue_s_keys():
    import math

    from fgtip.bench import planner
    r = planner.run(n=12, seed=3)
    assert {"planner_mean_attempts", "paper_rule_mean_attempts", "planner_mean_force_N", "paper_rule_mean_force_N",
            "force_limit_violations", "solve_ms_median", "objects"} <= set(r)
    # (no check of force_limit_violations: the solver's bounds make it 0 whatever the planner does)
    assert len(r["objects"]) == 12
    # the planner tips every object that can be tipped within the limits, in fewer attempts and with
    # less press than the paper's rule; every other object stops, saying why
    assert r["planner_tipped"] == r["tippable"] > 0
    assert r["planner_mean_attempts"] < r["paper_rule_mean_attempts"]
    assert r["planner_mean_total_force_N"] < r["paper_rule_mean_total_force_N"]
    assert r["untippable_stopped_with_reason"] == r["untippable"]
    assert math.isfinite(r["planner_mean_attempts"]) and "paper rule" in planner.report(r)


def test_realism_coverage_bench_writes_the_issue_s_keys(tmp_path):
    """One seed through the CLI (the bench's process pool with one job): the JSON has the issue's
    keys, fractions in [0, 1]."""
    out = tmp_path / "r.json"
    p = run_cli("-m", "fgtip.bench", "coverage", "--realism", "--seeds", "1", "--json", str(out))
    assert p.returncode == 0, p.stderr
    r = load_json(out)
    assert r["seeds"] == 1
    for key in ("single", "fused10", "baseline_single", "baseline_fused10"):
        assert set(r[key]) == {"m", "z_c", "mu_t", "theta_star"} and all(0 <= c <= 1 for c in r[key].values())
    assert "baseline" in p.stdout


def test_random_bench_refuses_a_bad_count():
    p = run_cli("-m", "fgtip.bench", "random", "--objects", "none")
    assert p.returncode != 0 and "--objects" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.slow
def test_random_bench_writes_the_issue_s_keys(tmp_path):
    """One drawn object through a whole session: the JSON has the issue's keys and the row its truth."""
    out = tmp_path / "r.json"
    p = run_cli("-m", "fgtip.bench", "random", "--objects", "1", "--seed", "5", "--out", str(tmp_path / "s"),
                "--json", str(out))
    assert p.returncode == 0, p.stderr
    r = load_json(out)
    assert {"objects", "complete", "max_abs_err", "coverage_95", "within_3pct"} <= set(r)
    assert r["objects"] == 1 and len(r["cases"]) == 1 and r["cases"][0]["status"] == "complete"
    assert r["complete"] == 1 and 0 <= r["coverage_95"] <= 1 and r["within_3pct"] in (0, 1)
    assert "all three within 3 %" in p.stdout


def test_check_is_refused_for_a_bench_without_a_bar():
    p = run_cli("-m", "fgtip.bench", "planner", "--check")
    assert p.returncode == 2 and "--check" in p.stderr and "Traceback" not in p.stderr
