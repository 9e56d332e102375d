"""python -m fgtip.session on the sim cell (issue 6): the whole estimation from what the sensors
report - perceive, Mode 1, press-and-pull over both edges with retries, estimate, report - and
the attempt's outcomes, faults, inadmissible objects and bad input. The truth is read only to
compare. CI runs the box and the short cases; FGTIP_FULL=1 adds the other objects, a random
pose, a user URDF and the issue's 4 x 10 trials."""
import json
import math
import os

import numpy as np
import pytest

from core.trial.reader import read_trial_set
from drivers.errors import SafetyLimitError
from fgtip.perception.clouds_file import load_clouds
from fgtip.perception.pipeline import perceive
from fgtip.session.__main__ import main
from fgtip.session.execute import execute
from fgtip.session.mode2 import run_attempt
from fgtip.session.runner import SessionSettings, edge_geometry, object_meta
from fgtip.session.sim_rig import SimRig
from fgtip.session.slip_check import SlipCheck, edge_rest
from fgtip.session.trial_dir import CLOUDS_FILE, SessionDirectory
from planner.arc import plan_longest_arc, press_orientations
from tests.helpers import independent_fit, run_cli

pytestmark = pytest.mark.e2e

PARAMS = ("m", "z_c", "mu_t")


def _load(path):
    with open(path) as f:
        return json.load(f)


def _check_accuracy(rep, tol=0.03, z_max=3.0):
    """The issue's 3 % for m, z_c, mu_t, and each error within z_max SDs. The 95 % interval's
    share of hits is the bar test's (>= 90 % over objects x parameters x trials): one session's
    three parameters all inside their 95 % intervals fails by design 1 time in 7."""
    gt = rep["ground_truth"]
    for k in PARAMS:
        e = rep["estimates"][k]
        assert abs(e["mean"] - gt[k]) / gt[k] < tol, (k, e["mean"], gt[k])
        assert abs(e["mean"] - gt[k]) < z_max * e["sd"], (k, e, gt[k])


def test_the_box_session_estimates_within_3_percent_and_the_directory_reproduces_it(tmp_path, capsys):
    out = tmp_path / "box"
    assert main(["--out", str(out), "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    assert "perceive" in printed and "mode1" in printed and "mode2" in printed and "session: complete" in printed
    rep = _load(out / "report.json")
    assert rep["schema"] == "fgtip.report/1" and rep["driver"] == "sim" and rep["x_c_source"] == "two_pivots"
    assert rep["session"]["status"] == "complete" and rep["session"]["trials_complete"] == 1
    _check_accuracy(rep)
    assert [t["edge"] for t in rep["trials"]] == ["near", "far"] and {t["group"] for t in rep["trials"]} == {1}
    for t in rep["trials"]:
        assert t["status"] == "ok" and t["press_attempts"][-1]["outcome"] == "tipped"
        assert all(a["outcome"] in ("tipped", "table_slid", "finger_slipped", "aborted") for a in t["press_attempts"])
    assert abs(rep["session"]["yaw_drift_deg"]) < 2.0
    # the sim's clocks per phase: the simulated time the phases account for is the session's
    # (the rest went on the rig's set-up), and the physics took part of each phase's wall time
    clocks, walls = rep["session"]["phases_clocks"], rep["session"]["phases_wall_s"]
    assert set(clocks) == set(walls) >= {"move", "perceive", "mode1", "mode2"}
    assert 0 < rep["session"]["sim_time_s"] - sum(c["sim_s"] for c in clocks.values()) < 20
    assert clocks["perceive"]["sim_s"] == 0 and clocks["mode2"]["sim_s"] > 30
    assert all(0 <= c["physics_wall_s"] < walls[k] for k, c in clocks.items())
    for name in ("report.html", "recording.rrd", "session.jsonl", "meta.json", "push_ft.csv.gz", "trial_01_ft.csv.gz",
                 "trial_02_meta.json"):
        assert (out / name).stat().st_size > 0, name
    html = (out / "report.html").read_text()
    assert html.count("<svg") >= 7 and "paper Table 2" in html and "not identified" not in html
    # the posterior predictive check: each trial alone over its edge, so in-sample
    for t in rep["trials"]:
        assert t["predictive"]["basis"] == "in_sample" and t["predictive"]["passed"], t["predictive"]
        assert t["predictive"]["inside_95"] >= 0.9
    assert "Posterior predictive check" in html and "FAILS" not in html
    # the trial directory alone: an independent fit of its samples (per edge the linear moment
    # fit A cos - B sin about the arc's pivot, m from the width, mu_t from the slip) agrees
    fit = independent_fit(str(out))
    for k in PARAMS:
        e = rep["estimates"][k]
        assert abs(fit[k] - e["mean"]) < 2 * e["sd"], (k, fit[k], e)
    # only sensor data went into meta.json: perception run again on the clouds it came from gives
    # the same pivot and width, which are not the scene's
    meta = _load(out / "meta.json")
    again = perceive(load_clouds(str(out / CLOUDS_FILE)))
    assert again.width == pytest.approx(meta["width"]["mean"], abs=1e-9) and "x_c" not in meta
    assert np.allclose(again.pivot_point, meta["pivot"]["point"], atol=1e-9)
    assert abs(meta["width"]["mean"] - meta["ground_truth"]["width"]) > 1e-5


@pytest.mark.parametrize("args, expected", [
    (["--object", "banana"], "banana: unknown object"),
    (["--object", "missing.urdf"], "unreadable URDF"),
    (["--object", "garbage.urdf"], "unreadable URDF"),
    (["--pose", "0.9,0,0"], "out of its reach"),
    (["--pose", "0.45,0"], "--pose: expected X,Y,YAW"),
    (["--trials", "0"], "--trials"),
    (["--x-c", "-0.1"], "--x-c"),
    (["--driver", "hardware"], "needs --cell"),
    (["--driver", "robot"], "--driver"),
    (["--dry-run"], "for --driver hardware"),
    (["--driver", "hardware", "--cell", "missing.toml"], "missing.toml"),
    (["--out", "/proc/fgtip-session"], "--out /proc/fgtip-session: not writable"),
    (["--seed", "-1"], "--seed"),
    (["--pose", "0.45,0.4,0"], "do not see the object whole"),  # in reach, beyond the low camera's view
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, expected):
    (tmp_path / "garbage.urdf").write_text("<robot><link")
    args = [os.path.join(tmp_path, a) if a.endswith(".urdf") else a for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "out")]
    p = run_cli("-m", "fgtip.session", *args)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fgtip.session: ") and expected in lines[0], p.stderr
    if "whole" not in expected:  # refused before anything is recorded
        assert not (tmp_path / "out").exists() or not os.listdir(tmp_path / "out")


def test_an_out_dir_that_holds_a_session_is_refused(tmp_path):
    (tmp_path / "meta.json").write_text("{}")
    p = run_cli("-m", "fgtip.session", "--out", str(tmp_path))
    assert p.returncode == 2 and "already holds a session" in p.stderr
    assert (tmp_path / "meta.json").read_text() == "{}"  # nothing recorded is overwritten


@pytest.fixture(scope="module")
def box_cell():
    rig = SimRig("box", (0.45, 0.0, 0.0), seed=4)
    yield rig
    rig.close()


def _one_attempt(rig, press_N, candidate=0, pull_max_N=40.0):
    rig.robot.move_joints(rig.park_q, 0.8)
    rest = perceive(rig.capture())
    point, axis, cands = edge_geometry(rest, "near")
    contact = cands[candidate][2] + [0.0, 0.0, rig.tool.fingertip_radius]
    arc = plan_longest_arc(point, axis, contact, rig.tool.flange_T_tip, rig.park_q, press_orientations(rest.x_O))
    check = SlipCheck(rig.capture, edge_rest(rest, point, axis), rig.tool.flange_T_tip)
    res = run_attempt(rig, arc, press_N, pull_max_N, check)
    return rest, cands[candidate], res


def test_a_light_press_lets_the_finger_slip_and_vision_says_so(box_cell):
    # the box needs ~1.2 N of pull to tip; a 0.6 N press lets the finger slip at 0.9 x 0.6 N
    _, _, res = _one_attempt(box_cell, 0.6)
    assert res.outcome == "finger_slipped" and res.stop == "vision"
    assert 0.3 < res.peak_pull_N < 0.75 and res.looks[-1].vision.tilt_rad < math.radians(0.5)
    assert set(np.unique(res.pose.state)) == {1, 2, 3, 5}  # no return: it never tipped


def test_a_press_far_from_the_edge_slides_the_box_and_vision_sees_the_pivot_move(box_cell):
    # a = 85 mm: tipping needs (m g x_c + F a) / h = 3.9 N, sliding mu_t (m g + F) = 2.6 N
    _, cand, res = _one_attempt(box_cell, 10.0, candidate=-1)
    assert cand[1] > 0.07
    assert res.outcome == "table_slid" and abs(res.looks[-1].vision.pivot_shift_m) > 0.004
    assert res.peak_pull_N == pytest.approx(0.156 * (0.676 * 9.81 + 10.0), rel=0.15)  # truth, to compare


def test_a_pull_at_its_limit_stops_the_arc(box_cell):
    _, _, res = _one_attempt(box_cell, 10.0, pull_max_N=0.8)  # tipping needs ~1.7 N
    assert res.outcome == "pull_limited" and res.stop == "pull_limit" and res.peak_pull_N >= 0.8


class _FailsMidArc:
    """The sim robot, failing on a servo step once the arc has run a while."""

    def __init__(self, robot, after):
        self.robot, self.after, self.n = robot, after, 0

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def servo(self, cmd):
        self.n += 1
        if self.n == self.after:
            raise SafetyLimitError("wrist force over the limit")
        return self.robot.servo(cmd)


def test_a_fault_keeps_the_partial_data_and_reports_the_failure(tmp_path):
    rig = SimRig("box", (0.45, 0.0, 0.0), seed=5)
    try:
        rig.robot = _FailsMidArc(rig.robot, after=5000)  # after the push (~2900 servo steps), in the first arc
        rep, rec = execute(rig, SessionDirectory(str(tmp_path)), SessionSettings(), record=False)
    finally:
        rig.close()
    assert rep["session"]["status"] == "failed" and rep["session"]["exit_code"] == 4
    assert "wrist force over the limit" in rep["session"]["why"][0]
    assert rep["trials"][0]["status"] == "failed" and rep["trials"][0]["press_attempts"][0]["outcome"] == "aborted"
    ts = read_trial_set(str(tmp_path))  # the push is there, readable
    assert ts.push is not None and not ts.trials
    assert rep["mode1"]["f_t_N"] == pytest.approx(0.156 * 0.676 * 9.81, rel=0.03)
    attempts = os.listdir(tmp_path / "attempts")
    assert "trial_01_attempt_01_ft.csv.gz" in attempts and "trial_01_attempt_01.json" in attempts


def _urdf(tmp_path, name, m, mu, size, com_z):
    p = tmp_path / f"{name}.urdf"
    ix = m * (size[1] ** 2 + size[2] ** 2) / 12
    p.write_text(f"<robot name='{name}'><link name='b'><contact><lateral_friction value='{mu}'/></contact>"
                 f"<inertial><origin xyz='0 0 {com_z}'/><mass value='{m}'/><inertia ixx='{ix}' iyy='{ix}' izz='{ix}' "
                 "ixy='0' ixz='0' iyz='0'/></inertial>"
                 f"<collision><origin xyz='0 0 {size[2] / 2}'/><geometry><box size='{size[0]} {size[1]} {size[2]}'/>"
                 "</geometry></collision></link></robot>")
    return str(p)


def test_a_slab_that_no_press_can_tip_gives_mode_1_only_and_says_so(tmp_path):
    # 4 kg, 0.2 m wide, 5 cm tall: tipping needs m g x_c / h = 78 N of pull, over the 40 N limit
    path = _urdf(tmp_path, "slab", 4.0, 0.3, (0.2, 0.2, 0.05), 0.025)
    code = main(["--object", path, "--pose", "0.50,0,0", "--out", str(tmp_path / "out"), "--quiet"])
    rep = _load(tmp_path / "out" / "report.json")
    assert code == 3 and rep["session"]["status"] == "limited"
    assert any("only Mode 1's product" in w for w in rep["session"]["why"])
    assert rep["mode1"]["f_t_N"] == pytest.approx(0.3 * 4.0 * 9.81, rel=0.03)
    assert rep["estimates"]["m"]["mean"] is None
    assert "pull" in rep["trials"][0]["reason"]


def test_an_object_that_will_not_slide_gives_mu_t_as_a_lower_bound(tmp_path):
    # 8 kg on rubber: sliding it takes 0.9 x 78 N, over the push's 45 N; it tips under a press
    path = _urdf(tmp_path, "anvil", 8.0, 0.9, (0.1, 0.1, 0.3), 0.15)
    code = main(["--object", path, "--pivots", "1", "--x-c", "0.05,0.001", "--out", str(tmp_path / "out"), "--quiet"])
    rep = _load(tmp_path / "out" / "report.json")
    assert code == 3 and rep["session"]["mode1"]["result"] == "stop_force"
    assert not (tmp_path / "out" / "push_ft.csv.gz").exists()  # a push without a slip is no slip measurement
    assert (tmp_path / "out" / "attempts" / "push_ft.csv.gz").exists()
    bound = rep["mu_t_lower_bound"]
    assert bound["mu_t"] < 0.9 and rep["estimates"]["mu_t"]["mean"] is None
    assert abs(rep["estimates"]["m"]["mean"] - 8.0) / 8.0 < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("name,pose", [("flashlight", "0.45,0,0"), ("heart", "0.45,0,0"), ("monitor", "0.50,0,0"),
                                       ("box", "0.44,0.03,0.4"), ("flashlight", "0.46,-0.04,-0.35")])
def test_the_paper_objects_and_yawed_poses(tmp_path, name, pose):
    assert main(["--object", name, "--pose", pose, "--out", str(tmp_path / "out"), "--quiet", "--seed", "1"]) == 0
    rep = _load(tmp_path / "out" / "report.json")
    _check_accuracy(rep)
    for t in rep["trials"]:  # issue 15: the model explains every trial it was fitted to
        assert t["predictive"]["passed"] and t["predictive"]["inside_95"] >= 0.9, (t["index"], t["predictive"])
    if name == "flashlight":
        assert abs(rep["session"]["yaw_drift_deg"]) < 2.0


# (name, m [kg], mu_t, size [m], CoM height [m], pose): visible top, reachable, rigid, slides under
# a low push. pybullet's primitive cylinder is left out: pressed, its contact with the table slid at
# ~0.6 of the mu_t a push measured (the flashlight's mesh base tips as it should).
USER_OBJECTS = [("carton", 1.2, 0.35, (0.08, 0.12, 0.22), 0.09, "0.45,0.02,0.2"),
                ("bottle", 0.5, 0.4, (0.06, 0.07, 0.26), 0.11, "0.43,-0.03,0.0"),
                # turned 17 deg: held stiffly along the pivot axis, the finger's force along its far
                # edge grew with the arc to ~1 N and rolled it onto a corner (AttemptSettings)
                ("bottle", 0.5, 0.4, (0.06, 0.07, 0.26), 0.11, "0.43,-0.03,-0.3")]


@pytest.mark.slow
@pytest.mark.parametrize("name,m,mu,size,com_z,pose", USER_OBJECTS)
def test_user_urdf_objects_that_meet_the_admissibility_table(tmp_path, name, m, mu, size, com_z, pose):
    path = _urdf(tmp_path, name, m, mu, size, com_z)
    assert main(["--object", path, "--pose", pose, "--out", str(tmp_path / "out"), "--quiet"]) == 0
    _check_accuracy(_load(tmp_path / "out" / "report.json"))


@pytest.mark.bench
@pytest.mark.parametrize("poses", ["default", "random"])
def test_the_issue_bar_four_objects_ten_trials_each(tmp_path, poses):
    """Issue 6's bar, as `python -m fgtip.bench session --check` judges it (fgtip.bench.session.misses):
    40/40 trials complete, the fused estimate within 3 % for m, z_c, mu_t, the truth inside the
    95 % interval for >= 90 % of (object, parameter, trial), the flashlight's yaw drift under 2 deg
    in every press-and-pull. About 20 minutes on two cores each: FGTIP_BENCH=1."""
    from fgtip.bench.session import misses, report, run
    r = run(trials=10, poses=poses, out=str(tmp_path))
    print(report(r))  # the bench's table: pytest -rP shows it
    assert misses(r) == []


def test_the_live_posterior_updates_while_tipping_and_can_end_the_arc_early(box_cell):
    from dataclasses import replace
    from dataclasses import replace as dc_replace

    from core.trial.records import Pivot, TrialSet
    from fgtip.estimator import resolve_priors
    from fgtip.session.mode2 import AttemptSettings
    from fgtip.settings import EstimatorSettings
    from fgtip.streaming import StreamingEstimator
    rig = box_cell
    rig.robot.move_joints(rig.park_q, 0.8)
    rest = perceive(rig.capture())
    point, axis, cands = edge_geometry(rest, "near")
    meta = replace(object_meta(rig.tool, rig.gravity, rest, 0.002, rest.x_c_prior, "box", None),
                   pivot=Pivot(point, axis, 0.002))
    streaming = StreamingEstimator(meta, resolve_priors(TrialSet("live", meta, (), None), EstimatorSettings()))
    arc = plan_longest_arc(point, axis, cands[0][2] + [0, 0, rig.tool.fingertip_radius], rig.tool.flange_T_tip,
                           rig.park_q, press_orientations(rest.x_O))
    # z_c's SD is x_c's prior relative SD (~60 %) times z_c: a 0.15 m target is met a few degrees in
    res = run_attempt(rig, arc, 3.0, 40.0, None, streaming, dc_replace(AttemptSettings(), zc_sd_stop_m=0.15))
    assert res.outcome == "tipped" and res.stop == "zc_sd"
    assert math.radians(3.0) < res.theta_reached_rad < math.radians(10.0)
    sds = [e["z_c"][1] for _, _, e in res.track if e.get("z_c") and e["z_c"][1] is not None]
    assert len(sds) >= 3 and sds[-1] < 0.15
