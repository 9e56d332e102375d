"""The public release's layout: its reversal hold, its push without a pose, no meta.json; the
importer; the dwell at the top of the arc; bad input of the new paths."""
import dataclasses
import json
import math
import os

import numpy as np
import pytest

from core.noise import NoiseModel
from core.trial.reader import read_trial_set
from core.trial.records import STATE_HOLD, STATE_PULL
from fgtip.estimator import estimate
from fgtip.settings import EstimatorSettings
from fgtip.synth import realism
from fgtip.synth.dataset import to_trial_set
from fgtip.synth.objects import SynthObject
from tests.helpers import load_json, run_cli

pytestmark = pytest.mark.e2e

LIGHT = SynthObject("light", 0.16, 0.040, 0.080, 0.25, 0.080, 0.16)  # the light object, 6 N press


@pytest.fixture(scope="module")
def release_dir(tmp_path_factory):
    """Three realistic trials of the box written exactly as the release lays out code/data/box/."""
    from fgtip.synth.objects import OBJECTS
    ds = realism.synthesize(OBJECTS["box"], n_trials=3, seed=5)
    return realism.write_release_layout(ds, str(tmp_path_factory.mktemp("release") / "box"))


def test_fixture_is_in_the_release_layout(release_dir):
    import gzip
    names = sorted(os.listdir(release_dir))
    assert names == ["push_ft.csv.gz"] + [f"trial_{i:02d}_{k}.csv.gz" for i in (1, 2, 3) for k in ("ft", "pose")]
    with gzip.open(os.path.join(release_dir, "trial_01_pose.csv.gz"), "rt") as f:
        rows = f.read().splitlines()
    assert rows[0] == "t_s,x,y,z,qx,qy,qz,qw,state"
    states = [int(r.rsplit(",", 1)[1]) for r in rows[1:]]
    runs = [s for i, s in enumerate(states) if i == 0 or s != states[i - 1]]
    assert runs == [1, 2, 3, 2, 4, 5]
    t_pose = np.array([float(r.split(",")[0]) for r in rows[1:]])
    with gzip.open(os.path.join(release_dir, "trial_01_ft.csv.gz"), "rt") as f:
        t_ft = np.array([float(r.split(",")[0]) for r in f.read().splitlines()[1:]])
    assert 70 < 1 / np.median(np.diff(t_pose)) < 90 and 440 < 1 / np.median(np.diff(t_ft)) < 500


def test_release_layout_and_importer_give_the_same_estimate(release_dir, tmp_path):
    out_a = tmp_path / "a" / "report.json"  # a directory that does not exist yet
    p = run_cli("-m", "fgtip.estimate", "--layout", "press-pull-tipping", "--object", "box", release_dir,
                "--out", str(out_a), "--quiet")
    assert p.returncode == 0, p.stderr
    imported = tmp_path / "imported"
    p = run_cli("-m", "fgtip.importers.press_pull", release_dir, "--object", "box", "--out", str(imported))
    assert p.returncode == 0, p.stderr
    assert os.path.exists(imported / "meta.json") and not os.path.exists(imported / "push_pose.csv.gz")
    p = run_cli("-m", "fgtip.estimate", str(imported), "--quiet")
    assert p.returncode == 0, p.stderr
    a, b = load_json(out_a), load_json(imported / "report.json")
    for k in ("m", "z_c", "mu_t", "theta_star"):
        assert a["estimates"][k]["mean"] == pytest.approx(b["estimates"][k]["mean"], rel=1e-3)
        assert a["estimates"][k]["sd"] == pytest.approx(b["estimates"][k]["sd"], rel=1e-3)
    assert a["x_c_source"] == "given" and all(t["status"] == "ok" for t in a["trials"])
    assert any("no push_pose" in w for w in a["warnings"])
    # the truth of the release's objects reaches the report, and the box's m is within 8 %
    assert a["ground_truth"]["m"] == 0.676
    assert abs(a["estimates"]["m"]["mean"] / 0.676 - 1) < 0.08


def test_release_layout_needs_its_object(release_dir):
    p = run_cli("-m", "fgtip.estimate", "--layout", "press-pull-tipping", release_dir)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "--layout press-pull-tipping: needs --object" in p.stderr
    p = run_cli("-m", "fgtip.estimate", "--layout", "press-pull-tipping", "--object", "mug", release_dir)
    assert p.returncode == 2 and "--object: expected one of" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_importer_refuses_a_folder_without_trials(tmp_path):
    (tmp_path / "src").mkdir()
    p = run_cli("-m", "fgtip.importers.press_pull", str(tmp_path / "src"), "--object", "box", "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "no trial_XX_ft.csv" in p.stderr and "Traceback" not in p.stderr


def test_out_that_cannot_be_created_is_one_line(release_dir, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = run_cli("-m", "fgtip.estimate", "--layout", "press-pull-tipping", "--object", "box", release_dir,
                "--out", str(blocker / "sub" / "r.json"), "--quiet")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--out: cannot create" in p.stderr


def _exact(seed, dwell_state=STATE_HOLD, dwell_s=0.5):
    real = dataclasses.replace(realism.Realism.off(), dwell_state=dwell_state, dwell_s=dwell_s)
    ds = realism.synthesize(LIGHT, n_trials=1, seed=seed, real=real, noise=NoiseModel.off(),
                            spec=dataclasses.replace(realism.TrialSpec(), press_N=6.0))
    ds.meta.pop("tool")  # the exact physics: the finger turns with the object, no skid
    return ds


@pytest.mark.parametrize("dwell_state", [STATE_HOLD, STATE_PULL])
def test_a_dwell_at_the_top_does_not_bias_the_estimate(dwell_state):
    """A 0.5 s dwell at the top, logged as hold (the release) or as pull, on noise-free exact
    physics: the estimate is the truth's, as without a dwell (labelled as pull and fitted, the
    dwell is fitted as if the moment there were the pull's)."""
    settings = EstimatorSettings()
    for ds in (_exact(3, dwell_s=0.0), _exact(3, dwell_state=dwell_state)):
        post = estimate(to_trial_set(ds), settings, per_trial=False).fused
        assert post.estimate("z_c").mean == pytest.approx(LIGHT.z_c, rel=2e-4)
        assert post.estimate("theta_star").mean == pytest.approx(math.atan2(LIGHT.x_c, LIGHT.z_c), abs=math.radians(0.005))


def test_the_rest_is_the_hold_before_the_pull():
    from core.models.phases import rest_mask
    st = np.array([1, 1, 2, 2, 2, 3, 3, 2, 2, 4, 4, 5])
    assert np.flatnonzero(rest_mask(st)).tolist() == [2, 3, 4]
    assert not rest_mask(np.array([1, 3, 3, 4])).any()


def test_push_without_pose_matches_the_push_with_its_pose():
    """The same realistic push: from the F/T alone (the sensor held at the rest orientation) and
    with a pose stream of that constant orientation give the same slip force."""
    from core.trial.records import PoseStream, Push
    from fgtip.preprocess.push import prepare_push
    from fgtip.synth.objects import OBJECTS
    ds = realism.synthesize(OBJECTS["heart"], n_trials=1, seed=2)
    ts = to_trial_set(ds)
    q = np.asarray(ds.meta["synthetic"]["base_q_tip"])
    st = EstimatorSettings()
    alone = prepare_push(ts.push, ts.meta, st, base_q_tip=q)
    t = ts.push.ft.t
    u = np.array([1.0, 0.0, 0.0])  # away from the robot in the release's cell
    # the generator's push: 2 s approach, the ramp at 3000 N/m and 5 mm/s, 5 s sliding, then release
    release = 2.0 + ds.truth["push"]["f_t"] / (3000.0 * 0.005) + 5.0
    pose = PoseStream(t=t, base_t_tip=np.array([0.6, 0, 0.02]) + 0.005 * t[:, None] * u,
                      base_q_tip=np.tile(q, (len(t), 1)), state=np.where(t < release, 6, 5))
    with_pose = prepare_push(Push(ts.push.ft, pose, "x"), ts.meta, st)
    assert alone.f_t == pytest.approx(with_pose.f_t, rel=2e-3)
    assert np.allclose(alone.direction, u, atol=0.02)
    truth = ds.truth["push"]["f_t"]
    assert abs(alone.f_t - truth) < 0.05 * truth


def test_push_without_pose_and_without_an_orientation_is_a_warning_not_a_crash(tmp_path):
    from fgtip.synth.objects import OBJECTS
    ds = realism.synthesize(OBJECTS["box"], n_trials=1, seed=1)
    ts = dataclasses.replace(to_trial_set(ds), trials=())
    r = estimate(ts, per_trial=False)
    assert r.fused is None and any("mu_t not estimated" in w and "push_base_q_tip" in w for w in r.warnings)


def test_fingertip_radius_is_optional(tmp_path):
    from tests.helpers import make_dir
    d = make_dir(tmp_path / "d")
    meta = load_json(os.path.join(d, "meta.json"))
    meta.pop("fingertip_radius")
    with open(os.path.join(d, "meta.json"), "w") as f:
        json.dump(meta, f)
    assert read_trial_set(d).meta.fingertip_radius is None
    p = run_cli("-m", "fgtip.estimate", d, "--quiet")
    assert p.returncode == 0, p.stderr


def test_a_declared_skid_is_taken_out_of_the_fingertip_path():
    """Noise-free exact physics but for a rigid ball's full skid (f = 1): undeclared, z_c reads
    high by percent; declared as tool.skid_frac [1, 1], the estimate is the truth's."""
    from fgtip.synth.objects import OBJECTS
    obj = OBJECTS["box"]
    real = dataclasses.replace(realism.Realism.off(), skid_frac=(1.0, 1.0))
    ds = realism.synthesize(obj, n_trials=1, seed=0, real=real, noise=NoiseModel.off())
    ds.meta["tool"] = {}
    plain = estimate(to_trial_set(ds), per_trial=False).fused.estimate("z_c").mean
    ds.meta["tool"] = {"skid_frac": [1.0, 1.0]}
    fixed = estimate(to_trial_set(ds), per_trial=False).fused.estimate("z_c").mean
    x_c_err = ds.meta["x_c"]["mean"] / obj.x_c  # the given x_c (exact here) sets z_c's scale
    assert plain / (obj.z_c * x_c_err) - 1 > 0.02
    assert fixed == pytest.approx(obj.z_c * x_c_err, rel=2e-3)


def test_a_skid_range_needs_the_fingertip_radius(tmp_path):
    from tests.helpers import make_dir
    d = make_dir(tmp_path / "d")
    meta = load_json(os.path.join(d, "meta.json"))
    meta.pop("fingertip_radius")
    meta["tool"] = {"skid_frac": [0, 1]}
    with open(os.path.join(d, "meta.json"), "w") as f:
        json.dump(meta, f)
    p = run_cli("-m", "fgtip.estimate", d)
    assert p.returncode == 2 and "meta.json: missing fingertip_radius (tool.skid_frac needs it)" in p.stderr


def test_exact_trials_are_seldom_widened_and_realistic_ones_say_why():
    """The discrepancy terms count only beyond the noise: exact-model trials (noise on) are
    rarely widened; the report carries each trial's discrepancy and the between-trial SDs."""
    from fgtip.report import build_report
    from fgtip.synth.dataset import synthesize
    from fgtip.synth.objects import OBJECTS
    ds = synthesize(OBJECTS["heart"], n_trials=6, seed=4, prior_error=False)
    res = estimate(to_trial_set(ds))
    widened = sum(bool(s.discrepancy.flags) for s in res.summaries.values())
    assert widened <= 1
    rep = build_report(res, to_trial_set(ds))
    assert rep["fusion"] == "random_effects" and set(rep["between_trial_sd"]) >= {"m", "z_c", "theta_star"}
    assert all("discrepancy" in t and set(t["discrepancy"]) == {"widened", "flags", "sd_rel"} for t in rep["trials"])
