"""The vision look and the EGM loop: on the emulated cell (real-time pace, the drivers over
loopback), how promptly the EGM loop answers the controller while a slip-check look runs on its
worker thread, against the same number of plain held periods right after it, in the same run.

    python -m fgtip.bench look [--repeats N] [--json FILE]

A figure, not a timed test: on a loaded machine (another test worker on the other core) the OS
scheduler, not the drivers, sets the tail of both windows. tests/test_vision_look_thread.py checks
what holds under any load: every message answered, the session's loop holding through the look."""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

PERIOD_S = 0.004  # EGM's


@dataclass
class Window:
    """What the EGM loop and the session's loop did while one piece of work ran."""
    wall_s: float  # the work's wall time [s]
    received: int  # EGM messages from the controller
    sent: int  # answers to it
    answer_s: np.ndarray  # the answers' receive-to-send times [s]
    held: list[float] = field(default_factory=list)  # perf_counter() at each held period of the session's loop
    t0: float = 0.0  # perf_counter() at the start


def held_window(rig, work, held: list[float]) -> tuple[object, Window]:
    """Run work() and read the EGM link's counters around it; held collects the session's held
    periods (hold() appends to it)."""
    stats = rig.robot.stats
    r, n = stats.received, stats.sent
    held.clear()
    t0 = time.perf_counter()
    out = work()
    wall = time.perf_counter() - t0
    sent = stats.sent - n
    answers = np.array(list(stats.answer_s)[-sent:] if sent > 0 else [])
    return out, Window(wall, stats.received - r, sent, answers, list(held), t0)


def look_and_plain(rig, check) -> tuple[object, Window, Window]:
    """One look on the worker thread while the session's loop holds the arm where it stands
    (fgtip.session.mode2.look_while_holding), then as many plain held periods: the look's
    verdict and the two windows."""
    from core.interfaces import ServoCommand
    from fgtip.session.mode2 import look_while_holding
    here = rig.robot.tool_pose()
    held: list[float] = []

    def hold():
        rig.robot.servo(ServoCommand(here))
        held.append(time.perf_counter())

    look, during = held_window(rig, lambda: look_while_holding(rig, check, 0.0, hold), held)
    _, plain = held_window(rig, lambda: [hold() for _ in range(max(len(during.held), 1))], held)
    return look, during, plain


def _figures(ws: list[Window]) -> dict:
    a = np.concatenate([w.answer_s for w in ws]) if ws else np.array([])
    return {"received": int(sum(w.received for w in ws)), "sent": int(sum(w.sent for w in ws)),
            "held": int(sum(len(w.held) for w in ws)), "wall_s": float(sum(w.wall_s for w in ws)),
            "answer_p50_ms": float(1e3 * np.quantile(a, 0.5)), "answer_p95_ms": float(1e3 * np.quantile(a, 0.95)),
            "answer_max_ms": float(1e3 * a.max()), "over_period": float(np.mean(a > PERIOD_S))}


def run(*, repeats: int = 10) -> dict:
    from drivers.cell import load_cell
    from fgtip.perception.pipeline import perceive
    from fgtip.session.hardware_rig import HardwareRig
    from fgtip.session.slip_check import SlipCheck
    from scenes.emulate.launch import EmulatorProcess, emulated_cell_file
    looks, plains, verdicts = [], [], []
    with tempfile.TemporaryDirectory() as d:
        cell = emulated_cell_file(d)
        with EmulatorProcess(cell, ["--pace", "realtime"]):
            rig = HardwareRig(load_cell(cell))
            try:
                check = SlipCheck(rig.capture, perceive(rig.capture()), rig.tool.flange_T_tip)
                for _ in range(repeats):
                    look, during, plain = look_and_plain(rig, check)
                    verdicts.append(look.verdict)
                    looks.append(during)
                    plains.append(plain)
            finally:
                rig.close()
    return {"repeats": repeats, "period_ms": 1e3 * PERIOD_S, "verdicts": verdicts,
            "look": _figures(looks), "plain": _figures(plains)}


def report(r: dict) -> str:
    lines = [f"The EGM loop while a vision look runs (emulated cell, real-time pace, {r['repeats']} looks; "
             f"EGM period {r['period_ms']:.0f} ms)",
             f"  {'window':<28} {'wall s':>7} {'messages':>9} {'answered':>9} {'held':>6} "
             f"{'p50 ms':>7} {'p95 ms':>7} {'max ms':>7} {'> period':>9}"]
    for key, name in (("look", "during the looks"), ("plain", "plain holds right after")):
        f = r[key]
        lines.append(f"  {name:<28} {f['wall_s']:>7.2f} {f['received']:>9} {f['sent']:>9} {f['held']:>6} "
                     f"{f['answer_p50_ms']:>7.2f} {f['answer_p95_ms']:>7.2f} {f['answer_max_ms']:>7.2f} "
                     f"{100 * f['over_period']:>8.1f} %")
    lines.append(f"  verdicts: {', '.join(sorted(set(r['verdicts'])))}")
    return "\n".join(lines)
