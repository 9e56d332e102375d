"""fgtip.session --resume DIR: a killed session goes on where it stopped - its trials kept, the
object perceived again and checked, the rest run - and ends with the estimate an uninterrupted
run gives; an object moved or changed since is refused, with the reason, before anything is
touched."""
import json
import os
import time

import pytest

from tests.helpers import run_cli
from tests.interrupting import kill_at, start

pytestmark = pytest.mark.e2e

# one pivot with a tight x_c (the box's is 0.05 m): the SDs are small enough for "within them" to bite
ARGS = ["--object", "box", "--trials", "2", "--pivots", "1", "--x-c", "0.05,0.0005", "--quiet"]


def _report(path):
    return json.loads((path / "report.json").read_text())


def _killed_and_resumed(tmp_path):
    """A two-trial session killed in its second trial's arc, then resumed: its directory."""
    out = tmp_path / "out"
    proc = start(tmp_path, [*ARGS, "--out", str(out)])
    kill_at(proc, str(out / "attempts" / "trial_02_attempt_01_pose.csv"), 2000)
    assert proc.returncode == -9 and (out / "trial_01_ft.csv.gz").exists() and not (out / "trial_02_ft.csv.gz").exists()
    kept = (out / "trial_01_ft.csv.gz").read_bytes()
    r = run_cli("-m", "fgtip.session", "--resume", str(out), cwd=os.path.dirname(os.path.dirname(__file__)))
    assert r.returncode == 0, r.stderr[-2000:]
    rep = _report(out)
    assert rep["session"]["status"] == "complete" and rep["session"]["trials_complete"] == 2
    assert [t["index"] for t in rep["trials"]] == [1, 2] and (out / "trial_01_ft.csv.gz").read_bytes() == kept
    assert rep["session"]["mode1"]["face"] == "near"  # what Mode 1 pushed, read back from the stopped session's log
    # the killed attempt's journal is kept, aside
    assert list((out / "attempts" / "before_resume_1").glob("trial_02_attempt_01_*.csv"))
    return out, rep


def test_a_killed_two_trial_session_resumes_keeping_its_first_trial(tmp_path):
    _, rep = _killed_and_resumed(tmp_path)
    gt = rep["ground_truth"]
    for k in ("m", "z_c", "mu_t"):
        e = rep["estimates"][k]
        assert abs(e["mean"] - gt[k]) < 3 * e["sd"], (k, e, gt[k])


@pytest.mark.slow  # the uninterrupted run beside it doubles the test's time: the full run
def test_a_killed_two_trial_session_resumes_to_the_uninterrupted_estimate(tmp_path):
    ref_out = tmp_path / "ref"
    ref = start(tmp_path, [*ARGS, "--out", str(ref_out)])
    _, b = _killed_and_resumed(tmp_path)
    assert ref.wait(timeout=400) == 0, ref.communicate()
    a = _report(ref_out)
    for k in ("m", "z_c", "mu_t"):
        ea, eb = a["estimates"][k], b["estimates"][k]
        assert abs(eb["mean"] - ea["mean"]) < min(ea["sd"], eb["sd"]), (k, ea, eb)


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A session killed once its object is recorded (meta.json written, Mode 1 under way)."""
    tmp = tmp_path_factory.mktemp("stopped")
    out = tmp / "out"
    proc = start(tmp, ["--object", "box", "--out", str(out), "--quiet"])
    kill_at(proc, str(out / "attempts" / "push_pose.csv"), 50)
    assert (out / "meta.json").exists()
    return out


@pytest.mark.parametrize("given, why", [(["--pose", "0.50,0.06,0.4"], "the object moved"),
                                        (["--object", "heart"], "a different object")])
def test_a_moved_or_different_object_is_refused_with_the_reason(stopped, given, why):
    before = sorted(os.listdir(stopped)), sorted(os.listdir(stopped / "attempts"))
    t0 = time.time()
    r = run_cli("-m", "fgtip.session", "--resume", str(stopped), *given)
    assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    after = sorted(os.listdir(stopped)), sorted(os.listdir(stopped / "attempts"))
    assert after[1] == before[1] and not [f for f in after[0] if f not in before[0] and not f.startswith("recording")]
    assert time.time() - t0 < 120


def test_resume_of_a_directory_no_session_wrote_is_one_line(tmp_path):
    r = run_cli("-m", "fgtip.session", "--resume", str(tmp_path))
    assert r.returncode == 2 and "session_args.json" in r.stderr and len(r.stderr.strip().splitlines()) == 1
