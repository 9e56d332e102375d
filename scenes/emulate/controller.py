"""The emulated IRB120 controller: the RAPID program's state (stopped / running, the `fgtip_cmd`
PERS that RWS sets), the EGM session it runs, and the "retreat" routine - the part of an IRC5 the
driver talks to. The physics and the clock belong to the cell (scenes/emulate/cell.py), which
calls period() every 4 ms of cell time."""
from __future__ import annotations

import socket
import threading
from dataclasses import dataclass, field

import numpy as np

from core.models import irb120 as K
from drivers.irb120 import egm
from scenes.emulate.faults import FaultyLink, LinkFaults

RETREAT_M, RETREAT_SPEED_M_S = 0.030, 0.020  # RAPID: MoveL Offs(CRobT(), 0, 0, 30), v20


@dataclass
class RapidState:
    """What RWS reads and writes. ctrlstate: motoron | motoroff | guardstop."""

    ctrlstate: str = "motoron"
    opmode: str = "AUTO"
    running: bool = False
    command: str = "idle"  # fgtip_cmd
    log: list[str] = field(default_factory=list)  # what happened, for the emulator's output


class EmulatedController:
    """EGM in joint mode towards (host, egm_port): sends EgmRobot each period while RAPID runs
    the "egm" command, takes the newest EgmSensor as the joint target. A target further than the
    joints can turn in one period is clipped (the real controller's speed supervision would stop)."""

    def __init__(self, q0: np.ndarray, flange_T_tip: np.ndarray, egm_address: tuple[str, int],
                 faults: LinkFaults = LinkFaults(), reply_timeout_s: float = 0.05, period_s: float = 0.004):
        self.state = RapidState()
        self.lock = threading.Lock()  # RWS threads and the period
        self.q_target = np.asarray(q0, float).copy()
        self.flange_T_tip = flange_T_tip
        self.period_s, self.reply_timeout_s = period_s, reply_timeout_s
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._addr = egm_address
        self._link = FaultyLink(faults, lambda b: self._sock.sendto(b, self._addr))
        self._seq = 0
        self._last_reply = None
        self._retreat: list[np.ndarray] = []
        self._egm_session = False
        self._held_reply = None
        self._applied = None  # the newest target's seqno applied
        self._reply_rng = np.random.default_rng(faults.seed + 1000)
        self.replies_dropped = 0
        self.egm_periods = 0  # periods with EGM running
        self.answered = 0  # of those, the ones whose target came in time
        self.received = self.malformed = self.stale = 0

    # ---- RWS ----------------------------------------------------------------------------
    def start(self) -> str | None:
        """RWS start: run fgtip_cmd once. None, or why it cannot."""
        with self.lock:
            if self.state.ctrlstate != "motoron":
                return f"the controller is in {self.state.ctrlstate}"
            self.state.running = True
            self.state.log.append(f"RAPID started: {self.state.command}")
            self._egm_session = False
            self._retreat = []
            return None

    def start_outage(self, t: float, duration_s: float) -> None:
        """No EgmRobot goes out for duration_s from cell time t."""
        self._link.start_outage(t, duration_s)

    def in_outage(self, t: float) -> bool:
        return self._link.in_outage(t)

    def stop(self, why: str = "RWS stop") -> None:
        with self.lock:
            if self.state.running:
                self.state.log.append(f"RAPID stopped ({why})")
            self.state.running = False

    # ---- the period ---------------------------------------------------------------------
    def period(self, q_measured: np.ndarray, t: float, lockstep: bool) -> np.ndarray:
        """One 4 ms period at cell time t [s]: EGM's exchange, or RAPID's retreat routine.
        Returns the joint target for the next period."""
        with self.lock:
            running, command = self.state.running, self.state.command
        if command == "egm" and (running or self._egm_session):
            # a stopped program's UC device still streams the state (RAPID stopped): the driver sees why
            self._egm_session = True
            self._exchange(q_measured, t, lockstep and running, apply=running)
        elif running and command == "retreat":
            self._retreat_step(q_measured)
        else:
            self._link.flush(t)
        return self.q_target

    def _exchange(self, q: np.ndarray, t: float, lockstep: bool, apply: bool = True) -> None:
        self._seq += 1
        self.egm_periods += apply
        with self.lock:
            fb = egm.RobotFeedback(self._seq, int(round(t * 1000)), q, self.state.ctrlstate == "motoron",
                                   self.state.running, self.state.running)
        sent = self._link.sent
        self._link.send(egm.pack_robot(fb), t)
        # Wait for the answer only to a message that went out now: the controller does not wait
        # at all, and a lost or held-back message has none coming.
        wait = lockstep and self._link.sent > sent
        self._sock.settimeout(self.reply_timeout_s if wait else 0.0)
        newest = self._held_reply
        self._held_reply = None
        while True:  # take everything waiting; in lockstep, wait for this period's answer
            try:
                buf = self._sock.recv(65536)
            except (TimeoutError, BlockingIOError, OSError):
                break
            self._sock.settimeout(0.0)  # answered: drain what else came, then go on
            f = self._link.faults
            r = self._reply_rng.random()
            if r < f.loss:  # the same faults on the way back
                self.replies_dropped += 1
                continue
            try:
                tgt = egm.parse_sensor(buf)
            except egm.EgmParseError:
                self.malformed += 1
                continue
            if r < f.loss + f.reorder and self._held_reply is None:
                self._held_reply = tgt  # arrives after the next one: stale by then
                continue
            if not egm.newer(tgt.seqno, self._last_reply):
                self.stale += 1
                continue
            self._last_reply, newest = tgt.seqno, tgt
            self.received += 1
        if newest is not None and not egm.newer(newest.seqno, self._applied):
            self.stale += 1
            newest = None
        if newest is not None and apply:
            self._applied = newest.seqno
            self.answered += 1
            q_new = np.clip(newest.q, K.LOWER, K.UPPER)
            step = K.MAX_SPEED * self.period_s
            if np.any(np.abs(q_new - self.q_target) > 1.5 * step):  # the controller's own supervision
                self.stop("joint speed supervision: a target further than the joints turn in one period")
                return
            self.q_target = q_new

    def _retreat_step(self, q: np.ndarray) -> None:
        if not self._retreat:
            T = K.tool_pose(q, self.flange_T_tip)
            n = int(np.ceil(RETREAT_M / (RETREAT_SPEED_M_S * self.period_s)))
            seed, path = q, []
            for k in range(1, n + 1):
                Tk = T.copy()
                Tk[2, 3] += RETREAT_M * k / n
                try:
                    seed = K.servo_step(Tk, self.flange_T_tip, seed, self.period_s)
                except K.IKError:
                    break
                path.append(seed)
            self._retreat = path or [q]
        self.q_target = self._retreat.pop(0)
        if not self._retreat:
            with self.lock:
                self.state.running, self.state.command = False, "idle"
                self.state.log.append("RAPID: retreat done")

    def close(self) -> None:
        self._sock.close()
