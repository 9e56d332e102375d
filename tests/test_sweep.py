"""fgtip.sweep: the spec's cases, the procedural objects, the outcome of a report, and the runner
(resumable, a crashing case a fault, the same cases on processes and on Ray) with a stand-in case
function; the real smoke sweep on both backends is behind FGTIP_FULL (tests/test_sweep_e2e.py)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from fgtip.sweep.__main__ import main
from fgtip.sweep.objects import Params, mesh, write_urdf
from fgtip.sweep.run import done_ids, outcome, sweep
from fgtip.sweep.spec import SpecError, load_spec

pytestmark = pytest.mark.unit


def _spec(tmp_path, text: str) -> str:
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return str(p)


def test_grids_cross_and_a_latin_hypercube_fills_its_ranges(tmp_path):
    s = load_spec(_spec(tmp_path, """
[sweep]
seed = 3
lhs_cases = 10
[params]
shape = ["box", "cylinder"]
fillet_mm = [0, 5, 10]
m = { range = [0.2, 2.0] }
mu_t = 0.4
"""))
    cases = s.cases()
    assert len(cases) == 2 * 3 * 10 and len({c.id for c in cases}) == 60
    ms = sorted({c.params.m for c in cases})
    assert len(ms) == 10 and 0.2 <= ms[0] and ms[-1] <= 2.0
    # a Latin hypercube: one sample in each tenth of the range
    assert sorted(int((m - 0.2) / 0.18) for m in ms) == list(range(10))
    assert {c.params.mu_t for c in cases} == {0.4} and [c.id for c in load_spec(s.path).cases()] == [c.id for c in cases]


def test_the_shipped_smoke_sweep_has_eight_cases():
    cases = load_spec("scenes/sweeps/smoke.toml").cases()
    assert len(cases) == 8 and {c.params.shape for c in cases} == {"box", "cylinder"}


@pytest.mark.parametrize("text, expected", [
    ("[params]\nbanana = 1\n", "[params] banana: unknown parameter"),
    ("[params]\nm = []\n", "[params] m: an empty grid"),
    ("[params]\nm = { range = [2, 1] }\n", "expected { range = [lo, hi] }"),
    ("[sweep]\nseed = 0\n[params]\nm = { range = [1, 2] }\n", "need lhs_cases > 0"),
    ("[sweep]\ntrials = 0\n", "[sweep] trials = 0 must be an integer >= 1"),
    ("[sweep]\npolicy = \"greedy\"\n", "policy = 'greedy': one of planner, paper, or a list of them"),
    ("[sweep]\npolicy = [\"paper\", \"paper\"]\n", "one of planner, paper, or a list of them"),
    ("[params]\nm = 9\n", "m = 9 must be a number in [0.1, 6.0]"),
    ("[params]\nshape = \"cone\"\n", "shape = 'cone'"),
    ("[sweep\n", "not TOML"),
])
def test_a_bad_spec_is_one_line_and_exit_2(tmp_path, capsys, text, expected):
    with pytest.raises(SpecError, match=None):
        load_spec(_spec(tmp_path, text))
    assert main([_spec(tmp_path, text), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err


@pytest.mark.parametrize("p", [Params(), Params(fillet_mm=20), Params(shape="cylinder", W=0.08, fillet_mm=10),
                               Params(shape="cylinder", W=0.12, H=0.1, fillet_mm=0)])
def test_an_object_is_a_closed_solid_of_its_size_whose_fillet_shrinks_the_base(p):
    m = mesh(p)
    assert m.is_watertight and m.is_convex
    D = p.D if p.shape == "box" else p.W
    assert np.allclose(m.bounds, [[-p.W / 2, -D / 2, 0], [p.W / 2, D / 2, p.H]], atol=1e-9)
    base = m.vertices[m.vertices[:, 2] < 1e-9]
    r = p.fillet_mm / 1e3
    assert base[:, 0].max() == pytest.approx(p.W / 2 - r, abs=1e-4)  # the flat under it ends where the round starts


def test_the_urdf_loads_in_pybullet_with_its_mass_friction_and_com(tmp_path):
    import pybullet as pb
    p = Params(m=1.3, mu_t=0.45, x_c_frac=0.3, z_c_frac=0.6, fillet_mm=6)
    path = write_urdf(p, str(tmp_path))
    cid = pb.connect(pb.DIRECT)
    try:
        b = pb.loadURDF(path, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        info = pb.getDynamicsInfo(b, -1, physicsClientId=cid)
        assert info[0] == pytest.approx(1.3) and info[1] == pytest.approx(0.45)
        assert np.allclose(info[3], [p.W / 2 - 0.3 * p.W, 0, 0.6 * p.H], atol=1e-6)
    finally:
        pb.disconnect(cid)


def _report(status="failed", why=(), mode1="slid", attempts=()):
    return {"session": {"status": status, "why": list(why), "mode1": {"result": mode1}},
            "trials": [{"press_attempts": [{"outcome": a} for a in attempts]}]}


@pytest.mark.parametrize("rep, expected", [
    (_report("complete"), "complete"),
    (_report(mode1="unreachable"), "unreachable"),
    (_report(attempts=("table_slid", "finger_slipped")), "finger_slip"),
    (_report(attempts=("finger_slipped", "table_slid")), "table_slide"),
    (_report(why=["no press-and-pull tipped the object within the limits: only Mode 1's product"]), "no_tip"),
    (_report(why=["Mode 1 did not slide the object: x; mu_t is a lower bound or missing"]), "no_slide"),
    (_report(why=["trial 01 (near edge) not_tipped: no press within the limits tips the object with a chance"]), "no_tip"),
    (_report(why=["the paper's rule asks for 37.3 N after 9 attempts, beyond the limit 30.0 N"]), "no_tip"),
    (_report(why=["no cluster of >= 15 voxels above the table"]), "lost"),
    (_report(why=["perception after the attempt: the object reaches the edge of the cameras' workspace: move it into "
                  "view"]), "lost"),  # not "unreachable": the arm reached it, and it moved away
    (_report(why=["trial 01 (near edge): no press point within reach: joint 4"]), "unreachable"),
    (_report(why=["internal error: ValueError: no sample of the belief explains a finger_slipped"],
             attempts=("finger_slipped",)), "fault"),  # fgtip's own error, not a slip of the method's
    (_report(why=["trial 02 (far edge) not_tipped: no press candidates"]), "no_tip"),
    (_report(why=["something else"]), "failed"),
])
def test_a_report_in_one_word(rep, expected):
    assert outcome(rep) == expected


def fake_case(case, out):
    """A stand-in for run_case: instant, its outcome a function of the parameters; shape cylinder
    with a fillet raises (a crashing case)."""
    if case.params.shape == "cylinder" and case.params.fillet_mm > 0:
        raise RuntimeError("boom")
    return {"id": case.id, "params": case.params.as_dict(), "outcome": "complete" if case.params.z_c_frac < 0.5 else "no_tip",
            "errors": {}, "wall_s": 0.0, **({"estimator": case.estimator} if case.estimator else {})}


def test_a_rerun_skips_what_is_done_and_a_crash_is_a_fault_not_a_stop(tmp_path):
    cases = load_spec("scenes/sweeps/smoke.toml").cases()
    rows = sweep(cases[:5], str(tmp_path), "local", 2, case_fn=fake_case, progress=False)
    assert len(rows) == 5 and done_ids(str(tmp_path)) == {c.id for c in cases[:5]}
    rows2 = sweep(cases, str(tmp_path), "local", 2, case_fn=fake_case, progress=False)
    assert {r["id"] for r in rows2} == {c.id for c in cases[5:]}
    lines = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert len(lines) == 8 and len({r["id"] for r in lines}) == 8
    faults = [r for r in lines if r["outcome"] == "fault"]
    assert len(faults) == 2 and all("boom" in r["error"] for r in faults)


def test_a_rerun_with_other_estimator_settings_is_refused_not_mixed_into_the_table(tmp_path):
    from dataclasses import replace

    from core.errors import FgtipError
    cases = [c for c in load_spec("scenes/sweeps/smoke.toml").cases() if c.params.shape == "box"][:2]
    inset = [replace(c, estimator={"edge_inset_range_m": (0.0, 1e-3)}) for c in cases]
    assert len(sweep(inset, str(tmp_path), "local", 1, case_fn=fake_case, progress=False)) == 2
    assert sweep(inset, str(tmp_path), "local", 1, case_fn=fake_case, progress=False) == []  # resumed: nothing left
    with pytest.raises(FgtipError, match="another --out"):
        sweep(cases, str(tmp_path), "local", 1, case_fn=fake_case, progress=False)


def test_a_line_cut_short_by_a_kill_is_run_again(tmp_path):
    cases = load_spec("scenes/sweeps/smoke.toml").cases()
    sweep(cases[:2], str(tmp_path), "local", 1, case_fn=fake_case, progress=False)
    with open(tmp_path / "results.jsonl", "a") as f:
        f.write('{"id": "' + cases[2].id + '", "outc')
    assert done_ids(str(tmp_path)) == {cases[0].id, cases[1].id}



def _rows(tmp_path):
    """Results of a made-up sweep over fillet_mm (0-20 mm by 0.5) and mu_t (0.1-0.7): below mu_t
    0.3 the table slides; else the errors are 1 % up to a 5 mm fillet and 20 % beyond, except
    one case (fillet 2 mm, mu_t 0.5) with a 10 % z_c error: the rule must hold through it."""
    rows = []
    for i, (f, mu) in enumerate((f, mu) for f in np.arange(0, 20.25, 0.5) for mu in (0.1, 0.3, 0.5, 0.7)):
        err = 0.01 if f <= 5 else 0.2
        rows.append({"id": f"c{i}", "params": {**Params(fillet_mm=float(f), mu_t=mu).as_dict()},
                     "outcome": "complete" if mu >= 0.3 else "table_slide", "wall_s": 30.0,
                     "errors": {"m": -err, "z_c": 0.1 if (f, mu) == (2.0, 0.5) else err, "mu_t": err, "x_c": 0.0}})
    with open(tmp_path / "results.jsonl", "w") as f:
        f.write("".join(json.dumps(r) + "\n" for r in rows) + '{"id": "cut sho')
    return rows


def test_a_rule_holds_through_a_stray_bad_case_and_says_how_many_support_it(tmp_path):
    from fgtip.sweep.report import rules, swept
    rows = _rows(tmp_path)
    assert swept(rows) == ["fillet_mm", "mu_t"]
    by = {(r.criterion, r.param, r.op): r for r in rules(rows)}
    z = by[("z_c", "fillet_mm", "<=")]  # 33 complete cases up to 5 mm, one of them bad: 97 %
    assert (z.bound, z.inside, z.inside_ok, z.outside, z.outside_ok) == (5.0, 33, 32, 90, 0)
    assert z.ci95[0] < 0.9 < 0.99 < z.ci95[1]
    assert z.text(0.03) == ("fillet_mm <= 5: |z_c error| <= 3 % in 32 of 33 complete cases (95 % CI 84-100 %); "
                            "outside it 0 of 90")
    m = by[("m", "fillet_mm", "<=")]
    assert (m.bound, m.inside_ok, m.inside) == (5.0, 33, 33)
    c = by[("complete", "mu_t", ">=")]
    assert (c.bound, c.inside_ok, c.inside, c.outside_ok) == (0.3, 123, 123, 0)
    assert ("good", "fillet_mm", "<=") not in by  # a third of its cases slide: no one-parameter rule of good


def test_a_parameter_that_makes_no_difference_gives_no_rule(tmp_path):
    from fgtip.sweep.report import rules
    rows = [r for r in _rows(tmp_path) if r["params"]["mu_t"] >= 0.3]
    assert not [r for r in rules(rows) if r.param == "mu_t"]


def test_the_region_is_a_box_over_both_parameters(tmp_path):
    from fgtip.sweep.report import region
    box = region(_rows(tmp_path))
    assert box.sides == (("fillet_mm", "<=", 5.0), ("mu_t", ">=", 0.3))
    assert (box.inside, box.inside_ok, box.outside_ok) == (33, 32, 0)


def test_the_report_command_writes_the_page_the_plots_and_the_rules(tmp_path, capsys):
    _rows(tmp_path)
    assert main(["report", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "164 cases, 32 good" in printed and "fillet_mm <= 5 and mu_t >= 0.3" in printed
    rep = json.loads((tmp_path / "report" / "report.json").read_text())
    assert rep["outcomes"] == {"complete": 123, "table_slide": 41} and rep["good"] == 32
    assert (tmp_path / "report" / "fillet_mm__mu_t.png").stat().st_size > 0
    assert "fillet_mm &lt;= 5: |z_c error|" in (tmp_path / "report" / "report.html").read_text()


def test_report_without_results_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "results.jsonl: missing" in err[0]


def test_each_object_runs_under_each_policy_with_one_seed_and_a_planner_id_as_before(tmp_path):
    one = load_spec(_spec(tmp_path, '[sweep]\nseed = 3\n[params]\nm = [0.5, 1.0]\n')).cases()
    both = load_spec(_spec(tmp_path, '[sweep]\nseed = 3\npolicy = ["planner", "paper"]\n[params]\nm = [0.5, 1.0]\n')).cases()
    assert [c.id for c in both if c.policy == "planner"] == [c.id for c in one]
    assert [c.id for c in both if c.policy == "paper"] == [c.id + "-paper" for c in one]
    pairs = {}
    for c in both:
        pairs.setdefault(c.object, []).append(c)
    assert len(pairs) == 2 and all(a.seed == b.seed and a.params == b.params for a, b in pairs.values())


def test_relabel_gives_old_rows_this_version_s_outcome_and_keeps_the_old_file(tmp_path, capsys):
    rep = _report(why=["trial 01 (near edge) not_tipped: no press within the limits tips the object with a chance of "
                       "at least 5% (best 0%) after 2 attempts"])
    rows = [{"id": "a", "params": {}, "outcome": "failed"}, {"id": "b", "params": {}, "outcome": "fault"}]
    (tmp_path / "cases" / "a" / "session").mkdir(parents=True)
    (tmp_path / "cases" / "a" / "session" / "report.json").write_text(json.dumps(rep))
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert main(["relabel", str(tmp_path)]) == 0
    assert "1 outcomes changed; failed -> no_tip: 1" in capsys.readouterr().out
    new = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert [r["outcome"] for r in new] == ["no_tip", "fault"]
    assert (tmp_path / "results.jsonl.before-relabel").read_text().count("failed") == 1


def test_a_pose_grid_s_complete_area_counts_its_cells():
    from fgtip.sweep.report import reach_area
    rows = [{"id": f"{x}{y}", "params": Params(x=x, y=y).as_dict(), "outcome": "complete" if x > 0.4 else "unreachable"}
            for x in (0.36, 0.42, 0.48) for y in (-0.1, 0.0, 0.1)]
    a = reach_area(rows)
    assert (a["cells"], a["complete"]) == (9, 6) and a["complete_m2"] == pytest.approx(6 * 0.06 * 0.1)
    assert reach_area(rows[:-1] + [{**rows[0], "id": "dup"}]) is None  # two cases in one cell: not a map


def _pol(obj, policy, outcome="complete", attempts=2, edges=2, press=(8.0, 10.0), violations=0, err=0.01):
    return {"id": obj if policy == "planner" else f"{obj}-{policy}", "object": obj, "policy": policy,
            "params": Params().as_dict(), "outcome": outcome, "attempts": attempts, "edges": edges,
            "press_N": max(press), "press_total_N": sum(press), "violations": violations,
            "errors": {"m": err, "z_c": -err, "mu_t": err, "x_c": 0.0}}


def test_the_policy_table_pairs_objects_run_under_both_and_counts_what_each_did():
    from fgtip.sweep.report import policy_table
    rows = [_pol("a", "planner", attempts=2), _pol("a", "paper", attempts=6, press=(5, 6.25, 7.8), err=0.02),
            _pol("b", "planner", attempts=2), _pol("b", "paper", outcome="no_tip", attempts=9, violations=1),
            _pol("c", "planner"), _pol("c", "paper", outcome="fault"),  # a fault: the pair is left out
            _pol("d", "planner")]  # run under one policy only: left out
    t = policy_table(rows)
    assert (t["objects"], t["complete_under_all"]) == (2, 1)
    pl, pa = t["policies"]["planner"], t["policies"]["paper"]
    assert (pl["complete"], pa["complete"]) == (2, 1)
    assert (pl["attempts_per_edge"], pa["attempts_per_edge"]) == (1.0, 3.75)  # (6/2 + 9/2) / 2
    assert pa["attempts_per_edge_complete_under_all"] == 3.0 and pa["limit_violations"] == 1
    assert pa["median_abs_error_complete_under_all"]["m"] == pytest.approx(0.02)
    assert policy_table([rows[0], rows[-1]]) is None  # one policy only: no table


def test_a_policy_table_with_no_pair_complete_writes_valid_json(tmp_path):
    from fgtip.sweep.report import write
    rows = [_pol("a", "planner", outcome="no_tip"), _pol("a", "paper", outcome="no_tip")]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    write(str(tmp_path))
    rep = json.loads((tmp_path / "report" / "report.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert rep["policy_table"]["policies"]["paper"]["attempts_per_edge_complete_under_all"] is None


def test_rows_written_before_a_parameter_existed_report_with_its_default(tmp_path):
    from fgtip.sweep.report import load, swept
    new = _pol("a", "planner")
    old = {**new, "id": "b", "params": {k: v for k, v in new["params"].items() if k != "mu_f"}}
    (tmp_path / "results.jsonl").write_text(json.dumps(old) + "\n" + json.dumps(new) + "\n")
    rows = load(str(tmp_path))
    assert all(r["params"]["mu_f"] == new["params"]["mu_f"] for r in rows) and swept(rows) == []


def test_retry_faults_runs_the_faulted_cases_again_and_their_new_rows_stand(tmp_path):
    from fgtip.sweep.report import load
    cases = load_spec("scenes/sweeps/smoke.toml").cases()
    sweep(cases, str(tmp_path), "local", 2, case_fn=fake_case, progress=False)  # 2 faults (cylinder, fillet)
    assert len(sweep(cases, str(tmp_path), "local", 2, case_fn=fake_case, progress=False)) == 0
    rows = sweep(cases, str(tmp_path), "local", 2, case_fn=fixed_case, progress=False, retry_faults=True)
    assert len(rows) == 2 and all(r["outcome"] != "fault" for r in rows)
    final = {r["id"]: r["outcome"] for r in load(str(tmp_path))}
    assert len(final) == 8 and "fault" not in final.values()


def fixed_case(case, out):
    """fake_case with its crash fixed."""
    return {"id": case.id, "params": case.params.as_dict(), "outcome": "complete", "errors": {}, "wall_s": 0.0}


def test_a_killed_case_s_half_written_session_is_set_aside_not_run_into(tmp_path):
    from fgtip.sweep.run import _set_aside
    s = tmp_path / "session"
    s.mkdir()
    (s / "meta.json").write_text("{}")
    _set_aside(str(s))
    assert not s.exists() and (tmp_path / "session.interrupted" / "meta.json").exists()
    s.mkdir()
    _set_aside(str(s))  # a second kill: the newer one is kept
    assert not (tmp_path / "session.interrupted" / "meta.json").exists()


def test_the_paired_error_difference_finds_a_policy_worse_on_every_object_and_not_one_that_differs_by_noise():
    from fgtip.sweep.report import paired_difference
    rng = np.random.default_rng(0)
    base = rng.uniform(0.002, 0.03, 40)  # what each object does to both policies
    worse = paired_difference([(b + 0.002 + rng.normal(0, 0.001), -b) for b in base])  # signs do not matter: |error|
    assert worse["p_worse"] < 0.01 and worse["ci"][0] > 0 and worse["worse_on"] >= 35
    same = paired_difference([(b + rng.normal(0, 0.001), b + rng.normal(0, 0.001)) for b in base])
    assert same["p_worse"] > 0.05 and same["ci"][0] < 0 < same["ci"][1]
    assert paired_difference([(0.01, 0.02)] * 4) is None  # too few objects to say
    # a missing or non-finite error leaves its pair out, not the table poisoned
    assert paired_difference([(0.01, 0.02)] * 4 + [(None, 0.01), (float("nan"), 0.01)]) is None
    assert paired_difference([(0.01, 0.02)] * 5 + [(float("nan"), 0.01)])["n"] == 5


def test_the_policy_table_compares_the_planner_with_the_other_policy_object_by_object():
    from fgtip.sweep.report import policy_table
    rows = [r for i in range(6) for r in (_pol(f"o{i}", "planner", err=0.01 + 0.001 * i),
                                          _pol(f"o{i}", "paper", err=0.02 + 0.001 * i))]
    d = policy_table(rows)["planner_minus"]
    assert d["policy"] == "paper" and d["m"]["n"] == 6 and d["m"]["mean"] == pytest.approx(-0.01)
    assert d["m"]["worse_on"] == 0 and d["m"]["p_worse"] > 0.5
