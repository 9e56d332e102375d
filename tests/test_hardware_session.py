"""Issue 7: the complete session through the real drivers (EGM + RWS, RDT, the camera frame
sources) over UDP and HTTP on loopback, against the emulated cell (python -m scenes.emulate)."""
import json
import math
import re

import pytest

from fgtip.session.__main__ import main
from scenes.emulate.launch import EmulatorProcess, emulated_cell_file
from scenes.objects import load_spec

pytestmark = pytest.mark.e2e

NAMES = ("m", "z_c", "mu_t")


def _report(out):
    with open(out / "report.json") as f:
        return json.load(f)


def _summary(lines: str) -> dict:
    m = re.search(r"max finger contact ([\d.]+) N, max joint travel ([\d.]+) rad, finger clearance ([\d.]+) mm", lines)
    return {"contact_N": float(m.group(1)), "travel_rad": float(m.group(2)), "clearance_m": float(m.group(3)) / 1e3} if m else {}


def _session(tmp_path, emu_args=(), session_args=(), name="out"):
    cell = emulated_cell_file(str(tmp_path))
    with EmulatorProcess(cell, list(emu_args)) as emu:
        code = main(["--driver", "hardware", "--cell", cell, "--yes", "--out", str(tmp_path / name), "--quiet",
                     "--object", "box", *session_args])
        log = emu.stop()
    print(log)
    try:
        log += "\nsession: " + " ".join(_report(tmp_path / name)["session"]["why"])
    except (OSError, KeyError, ValueError):
        pass
    return code, log


# The near edge alone with x_c known to 0.5 mm (the box's is 0.05 m): every driver and phase of a
# session at half the time of both edges, with SDs tight enough for the comparison to bite
NEAR = ["--pivots", "1", "--x-c", "0.05,0.0005"]


def _sim_box(tmp_path_factory, args=()):
    """The same scene through the sim driver."""
    out = tmp_path_factory.mktemp("sim") / "out"
    assert main(["--object", "box", "--out", str(out), "--quiet", "--seed", "0", *args]) == 0
    return _report(out)


@pytest.fixture(scope="module")
def sim_box(tmp_path_factory):
    return _sim_box(tmp_path_factory)


@pytest.fixture(scope="module")
def sim_box_near(tmp_path_factory):
    return _sim_box(tmp_path_factory, NEAR)


def test_the_near_edge_session_through_the_drivers_matches_the_sim_driver(tmp_path, sim_box_near):
    code, log = _session(tmp_path, session_args=NEAR)
    assert code == 0, log[-3000:]
    rep = _report(tmp_path / "out")
    assert rep["driver"] == "hardware" and rep["x_c_source"] == "prior"
    _matches(rep, sim_box_near, log)


@pytest.mark.slow  # both edges: twice the time of the one above (the full run)
def test_the_session_through_the_drivers_matches_the_sim_driver(tmp_path, sim_box):
    code, log = _session(tmp_path)
    assert code == 0, log[-3000:]
    rep = _report(tmp_path / "out")
    assert rep["driver"] == "hardware" and rep["x_c_source"] == "two_pivots"
    _matches(rep, sim_box, log)


def _matches(rep, sim_box, log):
    truth = load_spec("box").truth()
    for n in NAMES:
        hw, sim = rep["estimates"][n], sim_box["estimates"][n]
        both = math.hypot(hw["sd"], sim["sd"])
        assert abs(hw["mean"] - sim["mean"]) < 2 * both, (n, hw, sim)
        assert abs(hw["mean"] - truth[n]) < 3 * hw["sd"], (n, hw, truth[n])
    assert _summary(log)["contact_N"] < 60.0


@pytest.mark.slow  # the session through lossy links: a long variant of the one above (the full run)
def test_with_one_percent_loss_and_reordering_on_both_links_the_session_completes(tmp_path):
    code, log = _session(tmp_path, ["--loss", "0.01", "--reorder", "0.01", "--seed", "3"])
    _complete_and_near_the_truth(tmp_path, code, log)
    m = re.search(r"RDT sent (\d+) dropped (\d+)", log)
    assert int(m.group(2)) > 0  # the faults did act


def _complete_and_near_the_truth(tmp_path, code, log):
    assert code == 0, log[-3000:]
    rep = _report(tmp_path / "out")
    truth = load_spec("box").truth()
    for n in NAMES:
        e = rep["estimates"][n]
        assert abs(e["mean"] - truth[n]) < 3 * e["sd"], (n, e, truth[n])


def _failed_safely(tmp_path, code, log, why: str):
    assert code == 4, log[-3000:]
    rep = _report(tmp_path / "out")
    assert rep["session"]["status"] == "failed"
    assert re.search(why, " ".join(rep["session"]["why"])), rep["session"]["why"]
    attempts = list((tmp_path / "out" / "attempts").glob("*_ft.csv*"))
    assert attempts, "the aborted attempt's raw data is kept"
    sm = _summary(log)
    assert sm["contact_N"] < 60.0  # never over the force limit (the physics' own contact force)
    assert sm["clearance_m"] > 0.02  # the finger retreated off the object (30 mm)


@pytest.mark.slow  # the EGM-alive retreat, as the SIGINT test on this cell takes it (the full run)
def test_an_ft_outage_mid_arc_ends_the_motion_safely(tmp_path):
    code, log = _session(tmp_path, ["--ft-outage-at-deg", "2", "--ft-outage-ms", "100"])
    _failed_safely(tmp_path, code, log, r"F/T: no sample")


@pytest.mark.slow  # RAPID's retreat, as the EGM outage takes it (the full run)
def test_a_stopped_controller_ends_the_motion_safely(tmp_path):
    code, log = _session(tmp_path, ["--rapid-stop-at-deg", "2"])
    _failed_safely(tmp_path, code, log, r"controller stopped the motion")
    assert "RAPID: retreat done" in log


def test_an_egm_outage_mid_arc_ends_the_motion_safely(tmp_path):
    code, log = _session(tmp_path, ["--egm-outage-at-deg", "2", "--egm-outage-ms", "300"])
    _failed_safely(tmp_path, code, log, r"EGM: no usable message")


def test_a_saturated_sensor_stops_the_arm_within_one_period_and_the_report_names_it(tmp_path):
    """Status 0x80020000 with the counts frozen (a wrench that looks harmless, far under the force
    limit) 2 degrees into the arc, at the emulator's default EGM lag."""
    code, log = _session(tmp_path, ["--ft-saturate-at-deg", "2"], NEAR)
    _failed_safely(tmp_path, code, log, r"Net F/T status 0x80020000: transducer saturation or A/D error \(bit 17")
    onset = float(re.search(r"\[\s*([\d.]+) s\] fault: F/T saturation", log).group(1))
    why = " ".join(_report(tmp_path / "out")["session"]["why"])
    stopped = float(re.search(r"the arm stopped in the period at t = ([\d.]+) s", why).group(1))
    # the first saturated record goes out in the period after the onset's; the arm stops in the
    # period that receives it: one 4 ms period (the two clocks print whole ms)
    assert 0.0 <= stopped - onset <= 0.004 + 0.0011, (onset, stopped)
    ft = _report(tmp_path / "out")["session"]["ft_sensor"]
    assert ft["model"] == "net-ft" and ft["status_faults"] >= 1


@pytest.mark.slow  # the warning path through a whole near-edge session (unit: tests/test_netft.py)
def test_a_latched_monitor_condition_is_a_warning_reset_over_rdt_and_the_session_completes(tmp_path):
    code, log = _session(tmp_path, ["--ft-latch-at-deg", "2"], NEAR)
    _complete_and_near_the_truth(tmp_path, code, log)
    ft = _report(tmp_path / "out")["session"]["ft_sensor"]
    assert ft["status_warnings"] >= 1 and ft["latch_resets"] == 1 and ft["status_faults"] == 0
    assert "monitor condition latched (bit 16, warning)" in ft["warning"]
    assert "RDT latch resets 1" in log


@pytest.mark.slow  # the restart path through a whole near-edge session (unit: tests/test_netft.py)
def test_an_rdt_sequence_restart_mid_arc_keeps_the_stream_and_the_session_completes(tmp_path):
    code, log = _session(tmp_path, ["--ft-restart-at-deg", "2"], NEAR)
    _complete_and_near_the_truth(tmp_path, code, log)
    ft = _report(tmp_path / "out")["session"]["ft_sensor"]
    assert ft["restarts"] == 1 and ft["reordered"] == 0


def test_a_wrong_rws_password_fails_at_connect_in_one_line(tmp_path, capsys):
    cell = emulated_cell_file(str(tmp_path))
    text = open(cell).read()
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(text.replace('rws_password = "robotics"', 'rws_password = "robotic"'))
    assert 'rws_password = "robotic"' in wrong.read_text()
    with EmulatorProcess(cell) as emu:
        code = main(["--driver", "hardware", "--cell", str(wrong), "--yes", "--out", str(tmp_path / "o")])
        log = emu.stop()
    err = capsys.readouterr().err
    assert code == 4 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "401" in err and "rws_password" in err
    assert "RAPID started" not in log and _summary(log)["travel_rad"] < 1e-3


def test_a_real_run_asks_first_and_moves_nothing_without_a_yes(tmp_path, monkeypatch, capsys):
    cell = emulated_cell_file(str(tmp_path))
    monkeypatch.setattr("builtins.input", lambda: "n")
    with EmulatorProcess(cell) as emu:
        code = main(["--driver", "hardware", "--cell", cell, "--out", str(tmp_path / "o")])
        log = emu.stop()
    captured = capsys.readouterr()
    assert code == 2 and "Move? [y/N]" in captured.out and "nothing moved" in captured.err
    assert _summary(log)["travel_rad"] < 1e-3


def test_the_dry_run_connects_perceives_and_plans_without_moving(tmp_path, capsys):
    cell = emulated_cell_file(str(tmp_path))
    with EmulatorProcess(cell) as emu:
        code = main(["--driver", "hardware", "--cell", cell, "--dry-run"])
        log = emu.stop()
    out = capsys.readouterr().out
    assert code == 0, out + log[-2000:]
    assert "nothing moved, ready" in out and "Mode 1: push on the near face at" in out and "near edge: press" in out
    assert _summary(log)["travel_rad"] < 1e-3


def test_no_cell_file_or_a_cell_that_does_not_answer(tmp_path, capsys):
    assert main(["--driver", "hardware"]) == 2
    assert "--cell" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\negm_prot = 1\n")
    assert main(["--driver", "hardware", "--cell", str(bad)]) == 2
    assert "bad.toml" in capsys.readouterr().err
    cell = emulated_cell_file(str(tmp_path))  # nobody listens there
    assert main(["--driver", "hardware", "--cell", cell, "--yes", "--out", str(tmp_path / "o")]) == 4
    err = capsys.readouterr().err
    assert "RWS" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_at_the_controllers_real_time_pace_the_session_completes(tmp_path):
    """--pace realtime: EgmRobot every 4 ms of wall time whatever the driver does, as a real
    controller (lockstep hides a loop that misses its period while the session computes)."""
    code, log = _session(tmp_path, ["--pace", "realtime"])
    _complete_and_near_the_truth(tmp_path, code, log)
    m = re.search(r"EGM running (\d+), answered (\d+)", log)
    periods, replies = int(m.group(1)), int(m.group(2))
    # a figure, not a bar: how many periods' targets arrived within their own 4 ms (the rest, a
    # period late) depends on the machine's load - here the emulator and its renderer share it
    print(f"realtime: {replies}/{periods} periods answered within the period ({100 * replies / periods:.1f} %)")
    assert replies > 0
