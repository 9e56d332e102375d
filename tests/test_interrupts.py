"""SIGINT and SIGTERM mid-arc stop a session safely: exit 130 / 143, one line and no traceback,
report.json "interrupted", the interrupted attempt's streams under attempts/ in the trial format,
the finger off the object. On the sim rig here; on the emulated cell in
test_interrupts_hardware.py."""
import json
import signal

import pytest

from core.trial.reader import read_ft, read_pose
from core.trial.records import STATE_PULL, TRIAL_STATES
from tests.interrupting import interrupt_mid_arc, start

pytestmark = pytest.mark.e2e


def check_interrupted(out, code: int, err: str, sig: int, again: bool = False) -> dict:
    """What every interrupted session must leave; its report. again: more signals were sent (each
    that reached it after the first says the session is still stopping, and how to force-quit)."""
    assert code == 128 + sig, err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and (len(lines) >= 2 if again else len(lines) == 1), err
    assert all("kill -9" in line for line in lines[:-1]), lines
    err = lines[-1]
    name = signal.Signals(sig).name
    assert f"interrupted by {name} during trial 01 (near edge), attempt 1" in err, err
    rep = json.loads((out / "report.json").read_text())
    s = rep["session"]
    assert s["status"] == "interrupted" and s["exit_code"] == code, s
    assert s["trials_complete"] == 0 and "retreated" in s["why"][0], s
    assert [t["status"] for t in rep["trials"]] == ["interrupted"], rep["trials"]
    attempt = out / "attempts" / "trial_01_attempt_01"
    info = json.loads(attempt.with_suffix(".json").read_text())
    assert info["outcome"] == "interrupted", info
    ft, _ = read_ft(str(attempt) + "_ft.csv.gz")
    pose, _ = read_pose(str(attempt) + "_pose.csv.gz", TRIAL_STATES)
    assert len(ft.t) > 100 and (pose.state == STATE_PULL).sum() >= 50  # what was recorded up to the arc, kept
    assert pose.t[-1] <= ft.t[-1] + 0.1 and ft.t[-1] <= pose.t[-1] + 0.1  # both streams up to the stop
    assert not list(out.glob("attempts/*.csv")), "the journal became the attempt's files"
    return rep


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_mid_arc_stops_the_sim_session_safely(tmp_path, sig):
    out = tmp_path / "out"
    proc = start(tmp_path, ["--object", "box", "--out", str(out), "--quiet"])
    code, _, err = interrupt_mid_arc(proc, out, sig)
    rep = check_interrupted(out, code, err, sig)
    assert rep["session"]["mode1"]["result"] == "slid"  # what had completed is in the report
