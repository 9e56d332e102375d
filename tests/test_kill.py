"""SIGKILL at seeded moments of a sim session (in Mode 1's push, in the near edge's arc, in the
far edge's arc): what was recorded before survives - the completed trials estimate offline (the
far edge missing: from vision's x_c prior in meta.json, saying so) - and the running phase's
journal holds all but its last second (core.trial.journal)."""
import json
import os
import random

import pytest

from core.trial.journal import read_mark
from core.trial.reader import read_ft, read_pose
from core.trial.records import PUSH_STATES, TRIAL_STATES
from tests.helpers import run_cli
from tests.interrupting import kill_at, start

pytestmark = pytest.mark.e2e

_draw = random.Random(19)
MOMENTS = [("push", _draw.randint(10, 1500)), ("trial_01_attempt_01", _draw.randint(10, 10000)),
           ("trial_02_attempt_01", _draw.randint(10, 10000))]


# the near edge's moment in the full run only: the far edge's passes through one like it
@pytest.mark.parametrize("phase, rows", [pytest.param(*m, marks=pytest.mark.slow) if m[0] == "trial_01_attempt_01" else m
                                         for m in MOMENTS], ids=[f"{p}@{n}" for p, n in MOMENTS])
def test_a_killed_session_loses_at_most_its_last_second(tmp_path, phase, rows):
    out = tmp_path / "out"
    proc = start(tmp_path, ["--object", "box", "--out", str(out), "--quiet"])
    stem = out / "attempts" / phase
    t_kill, running = kill_at(proc, str(stem) + "_pose.csv", rows)
    assert proc.returncode == -9
    if running:  # the journal of the phase the kill cut short, up to its last flush
        mark = read_mark(str(stem))
        assert t_kill - mark["flushed_unix_s"] <= 1.0, (t_kill, mark)
        states = PUSH_STATES if phase == "push" else TRIAL_STATES
        ft, _ = read_ft(str(stem) + "_ft.csv")
        pose, _ = read_pose(str(stem) + "_pose.csv", states)
        assert len(ft.t) >= mark["ft_rows"] and len(pose.t) >= mark["pose_rows"] > 0, mark
        assert json.loads((out / "attempts" / f"{phase}.json").read_text())["outcome"] == "running"
    trials = sorted(p.name for p in out.glob("trial_*_ft.csv.gz"))
    r = run_cli("-m", "fgtip.estimate", str(out), "--out", str(tmp_path / "offline.json"))
    if not trials:  # nothing tipped yet: the estimate says there is no trial, in one line
        assert r.returncode != 0 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r
        return
    assert r.returncode in (0, 3), r.stderr
    rep = json.loads((tmp_path / "offline.json").read_text())
    assert {t["index"] for t in rep["trials"]} == {int(t[6:8]) for t in trials}
    m = rep["estimates"]["m"]
    assert m["mean"] is not None, rep["warnings"]
    if trials == ["trial_01_ft.csv.gz"]:  # the far edge missing: m from vision's prior
        assert rep["x_c_source"] == "prior" and any("vision's prior" in w for w in rep["warnings"]), rep["warnings"]
        truth = json.loads((out / "meta.json").read_text())["ground_truth"]
        assert abs(rep["estimates"]["z_c"]["mean"] - truth["z_c"]) < 3 * rep["estimates"]["z_c"]["sd"]
    assert os.path.exists(out / "meta.json")
