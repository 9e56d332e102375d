"""The vision look runs on a worker thread: on the emulated cell (real-time pace, the drivers over
loopback) the session's servo loop keeps holding and recording, period after period, while a look
runs, and the EGM loop answers every message as promptly as without a look. (The EGM loop has its
own thread, so it would answer during an inline look too: what tells the two apart is the
session's loop.)"""
import time

import numpy as np
import pytest

from core.interfaces import ServoCommand
from drivers.cell import load_cell
from fgtip.perception.pipeline import perceive
from fgtip.session.hardware_rig import HardwareRig
from fgtip.session.mode2 import look_while_holding
from fgtip.session.slip_check import SlipCheck
from scenes.emulate.launch import EmulatorProcess, emulated_cell_file

pytestmark = pytest.mark.e2e
PERIOD_S = 0.004  # EGM's


def test_the_egm_loop_answers_every_period_while_a_look_runs(tmp_path):
    cell = emulated_cell_file(str(tmp_path))
    with EmulatorProcess(cell, ["--pace", "realtime"]) as emu:
        rig = HardwareRig(load_cell(cell))
        try:
            rest = perceive(rig.capture())
            check = SlipCheck(rig.capture, rest, rig.tool.flange_T_tip)
            here = rig.robot.tool_pose()
            held = []

            def hold():
                rig.robot.servo(ServoCommand(here))
                held.append(time.perf_counter())

            stats = rig.robot.stats

            def window(work):
                """What the EGM loop did while work() ran: messages received, answered, and the
                answers' receive-to-send times [s]."""
                r, n = stats.received, stats.sent
                out = work()
                sent = stats.sent - n
                return out, stats.received - r, sent, np.array(list(stats.answer_s)[-sent:] if sent else [])

            t0 = time.perf_counter()
            look, received, sent, answers = window(lambda: look_while_holding(rig, check, 0.0, hold))
            wall = time.perf_counter() - t0
            look_held = list(held)
            held.clear()
            _, plain_received, _, plain_answers = window(lambda: [hold() for _ in range(len(look_held))])
        finally:
            rig.close()
        log = emu.stop()
    assert look.verdict == "follows", (look, log[-2000:])  # the object at rest, the arm parked
    # The controller sets the period (on a loaded machine the emulator sends fewer than
    # wall / 4 ms); what the drivers owe it is an answer to every message, within the period.
    assert wall > 0.05 and received >= 10, (wall, received)  # the look spanned many periods
    assert sent >= received - 1, (sent, received)
    # answered as promptly as when no look runs (the same number of held periods right after)
    p95, plain_p95 = np.quantile(answers, 0.95), np.quantile(plain_answers, 0.95)
    assert p95 < max(PERIOD_S, 2 * plain_p95), (p95, plain_p95)
    # the session's loop went on holding the press: an inline look would leave one gap as long as
    # the look. (A servo call waits for the next period, so on a loaded machine - another test
    # worker on the other core - the loop misses some periods: 84 % of them seen once.)
    assert np.max(np.diff([t0, *look_held])) < 0.25 * wall
    assert len(look_held) >= 0.5 * received, (len(look_held), received)
    print(f"look {wall:.2f} s: {received} EGM messages, {sent} answers, p95 {1e3 * p95:.2f} ms "
          f"(no look: {1e3 * plain_p95:.2f} ms over {plain_received} messages)")
