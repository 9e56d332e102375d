import os

import numpy as np
import pytest

from core.errors import DataQualityError
from core.trial.reader import read_trial_set
from tests.helpers import edit_json, make_dir, rewrite_csv, run_cli

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def clean_dir(tmp_path_factory):
    return make_dir(tmp_path_factory.mktemp("clean"), n_trials=2)


@pytest.mark.parametrize("gz", [False, True])
def test_roundtrip_plain_and_gz(tmp_path, gz):
    from fgtip.synth.dataset import synthesize, to_trial_set, write_dataset
    from fgtip.synth.objects import OBJECTS
    from tests.helpers import FAST
    ds = synthesize(OBJECTS["heart"], 2, 3, spec=FAST)
    write_dataset(ds, str(tmp_path), gz=gz)
    names = sorted(os.listdir(tmp_path))
    assert ("trial_01_ft.csv.gz" in names) == gz and "meta.json" in names and "trial_02_meta.json" in names
    ts = read_trial_set(str(tmp_path))
    mem = to_trial_set(ds)
    assert [t.index for t in ts.trials] == [1, 2]
    for a, b in zip(ts.trials, mem.trials):
        np.testing.assert_allclose(a.ft.wrench, b.ft.wrench, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(a.pose.base_t_tip, b.pose.base_t_tip, atol=1e-9)
        np.testing.assert_array_equal(a.pose.state, b.pose.state)
        np.testing.assert_allclose(a.meta.pivot.point, b.meta.pivot.point)
    assert ts.push is not None and ts.meta.x_c is not None


def copy_dir(src, dst):
    import shutil
    shutil.copytree(src, dst)
    return str(dst)


def first_trial(d, kind):
    return os.path.join(d, f"trial_01_{kind}.csv")


BAD_CASES = {
    "missing_pose": (lambda d: os.remove(first_trial(d, "pose")), "trial_01_pose.csv: missing"),
    "empty_ft": (lambda d: open(first_trial(d, "ft"), "w").close(), "trial_01_ft.csv: empty file"),
    "header_only": (lambda d: rewrite_csv(first_trial(d, "ft"), lambda L: L[:1]), "no data rows"),
    "wrong_columns": (lambda d: rewrite_csv(first_trial(d, "ft"), lambda L: ["t_s,fx,fy,fz,mx,my,mz"] + L[1:]),
                      "header: expected t_s,fx,fy,fz,tx,ty,tz"),
    "non_monotonic": (lambda d: rewrite_csv(first_trial(d, "ft"), lambda L: L[:100] + [L[50]] + L[100:]),
                      "t_s: not strictly increasing at data row"),
    "unknown_state": (lambda d: rewrite_csv(first_trial(d, "pose"),
                                            lambda L: L[:10] + [L[10].rsplit(",", 1)[0] + ",9"] + L[11:]),
                      "state: unknown id 9"),
    "axis_not_horizontal": (lambda d: edit_json(os.path.join(d, "trial_01_meta.json"),
                                                lambda m: m["pivot"].update(axis=[0, -0.9, 0.44])),
                            "pivot.axis is not horizontal"),
    "x_c_not_positive": (lambda d: edit_json(os.path.join(d, "meta.json"), lambda m: m["x_c"].update(mean=-0.01)),
                         "meta.json: x_c.mean = -0.01 must be > 0"),
    "bad_json": (lambda d: open(os.path.join(d, "meta.json"), "w").write("{"), "meta.json: not valid JSON"),
    "no_schema": (lambda d: edit_json(os.path.join(d, "meta.json"), lambda m: m.pop("schema")),
                  "meta.json: schema must be 'fgtip.trial/1'"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_is_one_line_naming_file_and_field(tmp_path, clean_dir, case):
    d = copy_dir(clean_dir, tmp_path / "d")
    for name in os.listdir(d):  # the test edits one trial: keep a single one
        if name.startswith("trial_02"):
            os.remove(os.path.join(d, name))
    mutate, expected = BAD_CASES[case]
    mutate(d)
    p = run_cli("-m", "fgtip.estimate", d)
    assert p.returncode != 0
    err = p.stderr.strip()
    assert "Traceback" not in p.stderr and len(err.splitlines()) == 1, p.stderr
    assert expected in err, err
    assert not os.path.exists(os.path.join(d, "report.json"))


def test_tilt_too_small_is_rejected(tmp_path):
    import dataclasses

    from tests.helpers import FAST
    d = make_dir(tmp_path / "d", spec=dataclasses.replace(FAST, eta=0.995))  # stops after ~1 deg
    p = run_cli("-m", "fgtip.estimate", d)
    assert p.returncode != 0 and "Traceback" not in p.stderr
    assert "tilt range" in p.stderr and "too small to separate x_c from z_c" in p.stderr


def test_few_nonfinite_rows_dropped_with_warning(tmp_path, clean_dir):
    d = copy_dir(clean_dir, tmp_path / "d")
    rewrite_csv(first_trial(d, "ft"), lambda L: [L[0]] + [",".join(l.split(",")[:1] + ["nan"] + l.split(",")[2:])
                                                          if 1000 <= i < 1200 else l for i, l in enumerate(L[1:])])
    ts = read_trial_set(d)
    assert any("dropped 200 non-finite rows" in w for w in ts.trials[0].warnings)
    p = run_cli("-m", "fgtip.estimate", d, "--quiet")
    assert p.returncode == 0, p.stderr
    from tests.helpers import load_json
    rep = load_json(os.path.join(d, "report.json"))
    assert any("non-finite" in w for w in rep["warnings"])


def test_many_nonfinite_rows_reject_the_trial(tmp_path, clean_dir):
    d = copy_dir(clean_dir, tmp_path / "d")
    rewrite_csv(first_trial(d, "ft"), lambda L: [L[0]] + [",".join(l.split(",")[:3] + ["inf"] + l.split(",")[4:])
                                                          if i % 10 == 0 else l for i, l in enumerate(L[1:])])
    with pytest.raises(DataQualityError):
        from core.trial.reader import read_ft
        read_ft(first_trial(d, "ft"))
    ts = read_trial_set(d)
    assert [i for i, _ in ts.rejected] == [1] and [t.index for t in ts.trials] == [2]
    p = run_cli("-m", "fgtip.estimate", d, "--quiet")
    assert p.returncode == 0  # trial 2 still gives the estimate
    from tests.helpers import load_json
    rep = load_json(os.path.join(d, "report.json"))
    statuses = {t["index"]: t["status"] for t in rep["trials"]}
    assert statuses == {1: "rejected", 2: "ok"}
    assert any("10.0 % > 5 %" in w for w in rep["warnings"])


def test_missing_directory_and_bad_options(tmp_path, clean_dir):
    p = run_cli("-m", "fgtip.estimate", str(tmp_path / "nope"))
    assert p.returncode != 0 and "not a directory" in p.stderr and "Traceback" not in p.stderr
    for opt, val, msg in (("--x-c", "0", "--x-c: MEAN must be > 0"), ("--x-c", "abc", "--x-c: expected MEAN[,SD]"),
                          ("--width", "0.1,-1", "--width: SD must be >= 0")):
        p = run_cli("-m", "fgtip.estimate", clean_dir, opt, val)
        assert p.returncode != 0 and msg in p.stderr and "Traceback" not in p.stderr, p.stderr


@pytest.mark.parametrize("override,expected", [
    ({"press_attempts": [{"press_N": "x", "outcome": "tipped"}]}, "press_attempts[0].press_N must be a number, not a string"),
    ({"press_attempts": [{"press_N": 5.0, "outcome": "banana"}]}, "press_attempts[0].outcome must be one of 'tipped'"),
    ({"x_c": {"mean": 0.05, "sd": 0.001}}, "x_c is not a per-trial key"),
    ({"edge": "left"}, "edge must be one of 'near', 'far', not 'left'"),
])
def test_bad_trial_meta(tmp_path, clean_dir, override, expected):
    from tests.helpers import edit_json
    d = copy_dir(clean_dir, tmp_path / "d")
    edit_json(os.path.join(d, "trial_01_meta.json"), lambda m: m.update(override))
    p = run_cli("-m", "fgtip.estimate", d)
    assert p.returncode != 0 and "Traceback" not in p.stderr and expected in p.stderr, p.stderr


def test_recorded_press_attempts_reach_the_report(tmp_path, clean_dir):
    from tests.helpers import edit_json, load_json
    d = copy_dir(clean_dir, tmp_path / "d")
    attempts = [{"press_N": 5.0, "outcome": "table_slid"}, {"press_N": 6.25, "outcome": "tipped"}]
    edit_json(os.path.join(d, "trial_01_meta.json"), lambda m: m.update(press_attempts=attempts))
    assert run_cli("-m", "fgtip.estimate", d, "--quiet").returncode == 0
    rep = load_json(os.path.join(d, "report.json"))
    assert rep["trials"][0]["press_attempts"] == attempts
