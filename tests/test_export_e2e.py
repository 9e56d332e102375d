"""Issue 15 end to end on the sim cell: a session, then the export command and the predictive
check through the CLIs (long: sessions; FGTIP_FULL=1)."""
from __future__ import annotations

import pytest

from fgtip.export.__main__ import main
from tests.helpers import load_json, offset_contact_moment

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def test_after_the_main_job_the_export_command_writes_assets_that_behave_as_measured(tmp_path):
    """Issue 15's must-show, end to end: the default session (the box), then the export command
    with 20 draws; every file there, the draws in the manifest, and --check passes both simulators."""
    from fgtip.session.__main__ import main as session
    run_dir, out = tmp_path / "box", tmp_path / "export"
    assert session(["--out", str(run_dir), "--quiet"]) == 0
    assert main([str(run_dir), "--format", "urdf,mjcf,usd", "--samples", "20", "--out", str(out), "--check"]) == 0
    for name in ("object.urdf", "object.xml", "object.usda", "meshes/object.obj", "manifest.json"):
        assert (out / name).stat().st_size > 0
    man = load_json(out / "manifest.json")
    assert len(man["samples"]["draws"]) == 20 and len(list((out / "samples").glob("draw_*.urdf"))) == 20


def test_a_sim_session_passes_and_an_offset_trial_of_it_fails_through_the_cli(tmp_path):
    """Issue 15 on the sim cell's data: a three-trial box session passes on every trial (leave one
    out), and with trial 03's F/T file offset by 10 % of m g x_c while in contact, fgtip.estimate
    warns about trial 03 and only it."""
    import json
    import shutil

    from core.trial.reader import read_trial_set
    from core.trial.writer import write_ft
    from fgtip.session.__main__ import main as session
    from tests.helpers import run_cli
    run = tmp_path / "box"
    assert session(["--trials", "3", "--out", str(run), "--quiet"]) == 0
    rep = json.loads((run / "report.json").read_text())
    assert len(rep["trials"]) == 6
    for t in rep["trials"]:
        assert t["predictive"]["basis"] == "leave_one_out" and t["predictive"]["passed"], t
    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    ts = read_trial_set(str(bad))
    e = rep["estimates"]
    worse = offset_contact_moment(ts, 3, 0.1 * e["m"]["mean"] * ts.meta.gravity * e["x_c"]["mean"])
    write_ft(str(bad / "trial_03_ft.csv.gz"), next(t for t in worse.trials if t.index == 3).ft)
    p = run_cli("-m", "fgtip.estimate", str(bad), "--out", str(tmp_path / "bad.json"))
    assert p.returncode == 0, p.stderr
    warned = [ln for ln in p.stdout.splitlines() if "posterior predictive check" in ln]
    assert len(warned) == 1 and "trial 03" in warned[0], p.stdout
    out = json.loads((tmp_path / "bad.json").read_text())
    assert [t["index"] for t in out["trials"] if not t["predictive"]["passed"]] == [3]
