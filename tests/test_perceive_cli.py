"""python -m fgtip.perceive (issue 4): the JSON record on the sim cell, and one-line errors."""
import json

import pytest

from tests.helpers import run_cli

pytestmark = pytest.mark.e2e


def test_json_record_has_the_issue_schema():
    p = run_cli("-m", "fgtip.perceive", "--object", "box", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert set(r) >= {"pivot", "width", "top_height", "push", "press_candidates", "com_xy_prior"}
    assert len(r["pivot"]["point"]) == 3 and len(r["pivot"]["axis"]) == 3
    assert abs(r["top_height"] - 0.30) < 0.002 and abs(r["width"] - 0.10) < 0.003
    assert all(set(c) == {"point", "h", "a"} for c in r["press_candidates"]) and r["press_candidates"]
    assert set(r["com_xy_prior"]) >= {"mean", "sd"}


@pytest.mark.parametrize("args,message", [
    (["--object", "teapot"], "unknown object"),
    (["--pose", "1,2"], "--pose"),
    (["--pose", "3,0,0"], "off the table"),
    (["--seed", "x"], "--seed"),
])
def test_bad_input_is_one_line_and_exit_2(args, message):
    p = run_cli("-m", "fgtip.perceive", *args)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0], p.stderr


def test_rerun_recording_is_written(tmp_path):
    path = tmp_path / "perception.rrd"
    p = run_cli("-m", "fgtip.perceive", "--object", "flashlight", "--rerun", str(path))
    assert p.returncode == 0, p.stderr
    assert "WARN" not in p.stderr
    assert path.stat().st_size > 10_000  # clouds, object, footprint, pivot, candidates


def test_rerun_to_an_unwritable_path_is_one_line():
    p = run_cli("-m", "fgtip.perceive", "--rerun", "/nonexistent/dir/x.rrd")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--rerun" in p.stderr
