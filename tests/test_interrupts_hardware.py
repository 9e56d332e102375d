"""SIGINT and SIGTERM mid-arc on the emulated cell (the real drivers over loopback): the session
stops as on the sim rig (test_interrupts.py), and the EGM arm's retreat takes the finger off the
object - as the emulator, not the session, measures it."""
import signal

import pytest

from scenes.emulate.launch import EmulatorProcess, emulated_cell_file
from tests.interrupting import interrupt_mid_arc, start
from tests.test_hardware_session import _summary
from tests.test_interrupts import check_interrupted

pytestmark = pytest.mark.e2e


# SIGTERM takes the SIGINT test's path on this cell with another number (both run on the sim rig):
# the full run only
@pytest.mark.parametrize("sig, again", [(signal.SIGINT, True), pytest.param(signal.SIGTERM, False, marks=pytest.mark.slow)],
                         ids=["SIGINT twice", "SIGTERM"])
def test_a_signal_mid_arc_stops_the_emulated_cell_session_safely(tmp_path, sig, again):
    """A second Ctrl-C while the finger retreats does not cut the retreat short."""
    cell = emulated_cell_file(str(tmp_path))
    out = tmp_path / "out"
    with EmulatorProcess(cell) as emu:
        proc = start(tmp_path, ["--driver", "hardware", "--cell", cell, "--yes", "--object", "box",
                                "--out", str(out), "--quiet"])
        code, _, err = interrupt_mid_arc(proc, out, sig, again=again)
        log = emu.stop()
    rep = check_interrupted(out, code, err, sig, again=again)
    assert "over EGM" in rep["session"]["why"][0], rep["session"]["why"]
    assert not again or "SIGINT again: still stopping safely" in err, err  # it came during the retreat
    sm = _summary(log)
    assert sm["contact_N"] < 60.0 and sm["clearance_m"] > 0.02, sm  # the finger left the object (30 mm)
