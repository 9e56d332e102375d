"""The vision look runs on a worker thread: on the emulated cell (real-time pace, the drivers over
loopback) the session's servo loop keeps holding and recording, period after period, while a look
runs, and the EGM loop answers every message. (The EGM loop has its own thread, so it would answer
during an inline look too: what tells the two apart is the session's loop.) How promptly it
answers is a figure of `python -m fgtip.bench look`, not a check here: with another test worker
on the other core the OS scheduler sets that tail, with or without a look."""
import numpy as np
import pytest

from drivers.cell import load_cell
from fgtip.bench.look import look_and_plain
from fgtip.perception.pipeline import perceive
from fgtip.session.hardware_rig import HardwareRig
from fgtip.session.slip_check import SlipCheck
from scenes.emulate.launch import EmulatorProcess, emulated_cell_file

pytestmark = pytest.mark.e2e


def test_the_session_loop_holds_and_the_egm_loop_answers_while_a_look_runs(tmp_path):
    cell = emulated_cell_file(str(tmp_path))
    with EmulatorProcess(cell, ["--pace", "realtime"]) as emu:
        rig = HardwareRig(load_cell(cell))
        try:
            check = SlipCheck(rig.capture, perceive(rig.capture()), rig.tool.flange_T_tip)
            look, during, plain = look_and_plain(rig, check)
        finally:
            rig.close()
        log = emu.stop()
    assert look.verdict == "follows", (look, log[-2000:])  # the object at rest, the arm parked
    # The controller sets the period (on a loaded machine the emulator sends fewer than
    # wall / 4 ms); what the drivers owe it is an answer to every message.
    assert during.wall_s > 0.05 and during.received >= 10, during  # the look spanned many periods
    assert during.sent >= during.received - 1, (during.sent, during.received)
    assert plain.sent >= plain.received - 1, (plain.sent, plain.received)
    # the session's loop went on holding the press: an inline look would leave one gap as long as
    # the look. (A servo call waits for the next period, so on a loaded machine - another test
    # worker on the other core - the loop misses some periods: 84 % of them seen once.)
    assert np.max(np.diff([during.t0, *during.held])) < 0.25 * during.wall_s
    assert len(during.held) >= 0.5 * during.received, (len(during.held), during.received)
