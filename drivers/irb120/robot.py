"""The IRB120 over EGM in joint mode: a control loop paced by the controller's EgmRobot messages
(250 Hz) answers every one with an EgmSensor joint target, and enforces the cell's limits there,
below the planner and the session.

Every period the loop
- reads the measured joints and the controller's state (motors, RAPID, EGM),
- checks the F/T sensor's status word (saturation, converter and CPU errors stop the arm in the
  period that sees them), the wrist wrench against the force and torque limits and that F/T
  samples still arrive,
- computes the next target: the current ServoCommand (with the admittance term along the press
  direction and the springs along the yield directions, as in the sim robot), a planned path of
  move_to / move_joints, or the hold,
- checks the target's tool speed and workspace, and sends it.
A violation, a silent controller or a stopped RAPID latches a fault: the finger retreats 30 mm
away from the contact (over EGM while it runs, else through RAPID's "retreat" command), and every
later call raises the fault. The session reads it as a driver fault: the attempt is aborted, its
data kept."""
from __future__ import annotations

import collections
import dataclasses
import math
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from core.interfaces import ForceTorqueSensor, JointState, Pose, Robot, ServoCommand, matrix_to_pose, pose_to_matrix
from core.models import irb120 as K
from drivers.errors import DriverError, JointLimitError, SafetyLimitError, SensorTimeoutError, UnreachableError
from drivers.irb120 import egm
from drivers.irb120.rws import RapidControl
from drivers.joint_move import checked_joint_move
from drivers.retreat import RETREAT_M, RETREAT_SPEED_M_S, retreat_direction
from drivers.servo_law import ServoLaw


@dataclass(frozen=True)
class ArmLimits:
    force_N: float  # |F| at the wrist
    torque_Nm: float
    speed_m_s: float  # tool speed
    workspace_min: np.ndarray  # shape=(3,) {B} box of the fingertip ball centre [m]
    workspace_max: np.ndarray
    ft_timeout_s: float  # no new F/T sample for this long (controller clock)
    egm_timeout_s: float  # no EgmRobot for this long (host clock)


@dataclass
class LinkStats:
    received: int = 0
    malformed: int = 0
    stale: int = 0  # late, reordered or repeated: older than the newest
    sent: int = 0
    answer_s: collections.deque = field(default_factory=lambda: collections.deque(maxlen=5000))  # receive -> send

    def answer_us(self, q: float) -> float:
        """The q-quantile of the time from a message's arrival to the answer [us], recent periods."""
        return float(np.quantile(np.array(self.answer_s), q) * 1e6) if self.answer_s else float("nan")


# a move has arrived when every joint is this close to its end: ~0.25 mm at the tip, so the first
# servo target after it is at most that far from the commanded end (0.06 m/s over one period)
SETTLED_RAD = 5e-4
SETTLE_MAX_S = 2.0  # after the 0.2 s settle, how long a move may wait for the joints to arrive [s]


class EgmArm(Robot):
    def __init__(self, ft: ForceTorqueSensor, rapid: RapidControl, flange_T_tip: np.ndarray,
                 tip_R_sensor: np.ndarray, limits: ArmLimits, egm_port: int, rate_hz: float = 250.0,
                 bind_host: str = "0.0.0.0", speed_ref: bool = True):
        """speed_ref: send each target's joint speed as EgmSensor.speedRef (the controller feeds
        it forward, so a path is followed without the filter's lag)."""
        self.ft, self.rapid, self.limits = ft, rapid, limits
        self.flange_T_tip = np.asarray(flange_T_tip, float)
        self.tip_R_sensor = np.asarray(tip_R_sensor, float)
        self.servo_rate_hz = rate_hz
        self.dt = 1.0 / rate_hz
        self.stats = LinkStats()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((bind_host, egm_port))
        self._sock.settimeout(limits.egm_timeout_s)
        self._peer = None
        self._cv = threading.Condition()
        self._cycle = 0
        self._fb: egm.RobotFeedback | None = None
        self._view: egm.RobotFeedback | None = None  # what joint_state() / tool_pose() report
        self._pose_of: tuple[egm.RobotFeedback, Pose] | None = None  # tool_pose() of one message
        self._checked: tuple[np.ndarray | None, np.ndarray | None] = (None, None)  # _check_target's last (q, tip)
        self._done: egm.RobotFeedback | None = None
        self._host_t = 0.0  # host time of the newest message
        self._q_cmd: np.ndarray | None = None
        self._cmd: ServoCommand | None = None
        self._path: list[np.ndarray] = []  # joint targets, one a period
        self._law = ServoLaw()  # the sim robot's force regulation
        self._fault: DriverError | None = None
        self._retreat = None  # (start pose, direction, periods, done) while a retreat runs
        self._alive = False
        self._seq = 0
        self.speed_ref = speed_ref
        self._q_sent: np.ndarray | None = None  # the last target sent
        self._tm: int | None = None  # header.tm unwrapped [ms]
        self._ft_count, self._ft_covered_t = -1, 0.0  # F/T samples taken; controller time they cover [s]
        self._thread: threading.Thread | None = None
        self._seen_running = False
        self.watch_wrench = False  # set once the F/T is tared: untared offsets are no contact load
        self._rapid_retreat: threading.Thread | None = None
        self._retreated = ""  # how the last fault's retreat went
        self._servoing = False  # the last motion was servo() (maybe in contact), not a move
        self._trusted: np.ndarray | None = None  # the wrench of the last period without a status fault
        self._distrust_wrench = False  # a status fault: the newest sample does not steer the retreat

    # ---- session ------------------------------------------------------------------------
    def connect(self, timeout_s: float = 5.0) -> None:
        """Start RAPID's EGM command and the loop; returns once the first message is answered."""
        st = self.rapid.state()
        if not st.can_start:
            raise DriverError(f"the controller is in {st.ctrlstate}, {st.opmode}: RAPID starts remotely only in "
                              "motoron and AUTO")
        self.rapid.run("egm")
        self._alive = True
        self._thread = threading.Thread(target=self._loop, name="egm", daemon=True)
        self._thread.start()
        t_end = time.monotonic() + timeout_s
        with self._cv:
            while self._fb is None and self._fault is None:
                if not self._cv.wait(timeout=max(0.0, t_end - time.monotonic())):
                    break
        if self._fb is None:
            port = self._sock.getsockname()[1]
            self.close()
            raise SensorTimeoutError(f"no EGM message on UDP port {port} within {timeout_s:g} s: "
                                     "is the UC device set to this PC's address and is RAPID running EGMRunJoint?")

    def close(self) -> None:
        """Leaves the finger out of contact where it can: a retreat in progress finishes, and a
        finger still loaded (Ctrl-C mid-press) retreats first; then RAPID stops."""
        alive = self._thread is not None and self._thread.is_alive()
        # Only a servo (a push, a press, a pull) leaves the finger on something: after a move
        # (the session ends with one to the park pose) the reading is the tool's own weight at
        # another orientation than the tare's, a few N that are no contact.
        if alive and self._fault is None and self.watch_wrench and self._servoing:
            b = self.ft.latest(1)
            if len(b.t) and np.linalg.norm(b.wrench[-1][:3]) > 2.0:
                self._latch(DriverError("closed in contact"), egm_alive=True)
        t_end = time.monotonic() + 3.0
        while alive and self._retreat is not None and time.monotonic() < t_end and self._thread.is_alive():
            time.sleep(0.01)
        self._alive = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._rapid_retreat is not None:
            self._rapid_retreat.join(timeout=12.0)  # RAPID's retreat ends by itself: not cut short
        try:
            self.rapid.stop()
        except DriverError:
            pass
        self._sock.close()

    def clock(self) -> float:
        """The controller's clock [s]: the newest message's time, plus the host time since (at
        most one period)."""
        fb = self._fb
        if fb is None:
            return 0.0
        return fb.tm_ms / 1000.0 + min(time.monotonic() - self._host_t, self.dt)

    # ---- the loop -----------------------------------------------------------------------
    def _loop(self) -> None:
        try:
            self._loop_body()
        except Exception as e:  # a bug or a library's error must not leave the session waiting
            self._latch(DriverError(f"EGM loop: {type(e).__name__}: {e}"), egm_alive=False)

    def _loop_body(self) -> None:
        last_ok = time.monotonic()

        def silent() -> bool:
            """No usable message for the timeout: silence, or only stale / malformed datagrams (a
            controller that restarted its counter). Asked only when the socket has nothing newer,
            so a loop that was itself held up (the GIL) first works through what is queued."""
            if self._fb is not None and time.monotonic() - last_ok > self.limits.egm_timeout_s:
                self._latch(SensorTimeoutError(f"EGM: no usable message from the controller for "
                                               f"{1e3 * (time.monotonic() - last_ok):.0f} ms"), egm_alive=False)
                return True
            return False

        while self._alive:
            try:
                buf, peer = self._sock.recvfrom(65536)
                t_in = time.perf_counter()
            except TimeoutError:
                if silent():
                    return
                continue
            except OSError:
                if not self._alive or silent():
                    return
                continue  # e.g. an ICMP error reported on the socket
            try:
                fb = egm.parse_robot(buf)
            except egm.EgmParseError:
                self.stats.malformed += 1
                if silent():
                    return
                continue
            if self._fb is not None and not egm.newer(fb.seqno, self._fb.seqno):
                self.stats.stale += 1
                if silent():
                    return
                continue
            self.stats.received += 1
            self._tm = egm.unwrap_ms(fb.tm_ms, self._tm)
            if self._tm != fb.tm_ms:
                fb = dataclasses.replace(fb, tm_ms=self._tm)
            last_ok = time.monotonic()
            self._peer, self._host_t = peer, last_ok
            with self._cv:
                first = self._fb is None
                self._fb = fb
                if first:
                    self._q_cmd = fb.q.copy()
            running = fb.motors_on and fb.rapid_running and fb.egm_running
            if not running:
                what = ("motors off" if not fb.motors_on else "RAPID stopped" if not fb.rapid_running
                        else "EGM not running")
                if self._seen_running:
                    self._latch(SafetyLimitError(f"the controller stopped the motion ({what})"), egm_alive=False)
                    return
                # starting up: RAPID reaches EGMRunJoint after the first messages; answer, hold
            self._seen_running = self._seen_running or running
            q = self._next_target(fb)
            self._send(q)
            self.stats.answer_s.append(time.perf_counter() - t_in)
            with self._cv:
                self._cycle += 1
                self._done = fb  # the message this period answered
                self._cv.notify_all()

    def _send(self, q: np.ndarray) -> None:
        self._seq += 1
        qd = None
        if self.speed_ref:
            qd = np.zeros(6) if self._q_sent is None else (q - self._q_sent) / self.dt
        self._q_sent = q
        try:
            self._sock.sendto(egm.pack_sensor(egm.SensorTarget(self._seq, q, qd)), self._peer)
            self.stats.sent += 1
        except OSError:
            pass

    def _next_target(self, fb: egm.RobotFeedback) -> np.ndarray:
        if self._fault is None:
            try:
                self._check_wrench(fb)
                q = self._planned()
                self._check_target(q)
                self._q_cmd = q
            except DriverError as e:
                self._latch(e, egm_alive=True)
        if self._fault is not None and self._retreat is not None:
            self._q_cmd = self._retreat_step()
        return self._q_cmd

    def _retreat_step(self) -> np.ndarray:
        """The next period of the retreat: one servo step along the planned line (computed a
        period at a time: the whole line at once would make this period's answer late), ending
        early at the workspace's border or where the arm cannot follow."""
        T0, away, n, k = self._retreat
        Tk = T0.copy()
        Tk[:3, 3] += away * RETREAT_M * (k + 1) / n
        inside = np.all(Tk[:3, 3] >= self.limits.workspace_min) and np.all(Tk[:3, 3] <= self.limits.workspace_max)
        try:
            q = _ik_servo(Tk, self.flange_T_tip, self._q_cmd, self.dt) if inside else None
        except DriverError:
            q = None
        if q is None or k + 1 >= n:
            # the account first: retreat() takes the plan's end for the retreat's
            self._retreated = (f"retreated {1e3 * RETREAT_M * (k + 1) / n:.0f} mm over EGM" if q is not None
                              else f"retreated {1e3 * RETREAT_M * k / n:.0f} mm over EGM (stopped at the "
                                   + ("workspace's border)" if not inside else "arm's reach)"))
            self._retreat = None
            return self._q_cmd if q is None else q
        self._retreat = (T0, away, n, k + 1)
        return q

    def _planned(self) -> np.ndarray:
        with self._cv:
            cmd, path = self._cmd, self._path
            if path:
                return path.pop(0)
        if cmd is None:
            return self._q_cmd
        T = self._law.base_T_tip(cmd, pose_to_matrix(cmd.target), self.dt, self._force_along)
        return _ik_servo(T, self.flange_T_tip, self._q_cmd, self.dt)

    def _force_along(self, direction: np.ndarray) -> float:
        """The finger's force on the environment along direction [N], from the newest samples."""
        batch = self.ft.latest(4)
        if not len(batch.t):
            return 0.0
        base_R_sensor = K.tool_pose_floats(self._fb.q, self.flange_T_tip)[:3, :3] @ self.tip_R_sensor
        return float(-(base_R_sensor @ batch.wrench.mean(axis=0)[:3]) @ direction)

    def _check_wrench(self, fb: egm.RobotFeedback) -> None:
        t = fb.tm_ms / 1000.0
        self.ft.poll()  # what arrived before this period's message counts now
        n = self.ft.samples_received
        if n:  # from the first sample on (before it, nothing moves: _require_ft)
            # The samples taken now cover 1/rate each from now on: a burst (a late sender catching
            # up) covers the periods that follow it, silence uncovers them.
            if self._ft_count < 0:
                self._ft_count, self._ft_covered_t = n, t
            if n > self._ft_count:
                self._ft_covered_t = max(self._ft_covered_t, t) + (n - self._ft_count) / self.ft.rate_hz
                self._ft_count = n
            elif t - self._ft_covered_t > self.limits.ft_timeout_s:
                raise SensorTimeoutError(f"F/T: no sample for {1e3 * (t - self._ft_covered_t):.0f} ms "
                                         f"(limit {1e3 * self.limits.ft_timeout_s:.0f} ms)")
        # the sensor's own word on its samples, before their values: a saturated gauge's wrench
        # can look harmless
        why = self.ft.take_status_fault()
        if why is not None:
            self._distrust_wrench = True  # the retreat's direction then comes from the last trusted sample
            raise SafetyLimitError(f"F/T: {why}; the arm stopped in the period at t = {t:.3f} s")
        batch = self.ft.latest(1)
        self._trusted = batch.wrench[-1].copy() if len(batch.t) else None
        if len(batch.t) and self.watch_wrench:
            w = batch.wrench[-1]
            f, tq = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
            if f > self.limits.force_N:
                raise SafetyLimitError(f"wrist force {f:.1f} N over the {self.limits.force_N:.0f} N limit")
            if tq > self.limits.torque_Nm:
                raise SafetyLimitError(f"wrist torque {tq:.2f} N m over the {self.limits.torque_Nm:.1f} N m limit")

    def _check_target(self, q: np.ndarray) -> None:
        p = K.tool_pose_floats(q, self.flange_T_tip)[:3, 3]
        if np.any(p < self.limits.workspace_min) or np.any(p > self.limits.workspace_max):
            raise SafetyLimitError(f"target {np.round(p, 3).tolist()} m outside the workspace "
                                   f"{self.limits.workspace_min.tolist()}..{self.limits.workspace_max.tolist()}")
        # the last period's target was checked then: its tip position is kept, not recomputed
        q_was, p_was = self._checked
        if q_was is not self._q_cmd:
            p_was = K.tool_pose_floats(self._q_cmd, self.flange_T_tip)[:3, 3]
        self._checked = (q, p)
        v = float(np.linalg.norm(p - p_was)) / self.dt
        if v > 1.05 * self.limits.speed_m_s:
            raise SafetyLimitError(f"tool speed {v:.3f} m/s over the {self.limits.speed_m_s:.2f} m/s limit")

    def _latch(self, e: DriverError, egm_alive: bool) -> None:
        """Keep the first fault, plan the retreat, stop every planned motion."""
        with self._cv:
            if self._fault is None:
                self._fault = e
                self._path, self._cmd = [], None
                if egm_alive:
                    self._retreat = self._retreat_plan()
            self._cv.notify_all()
        if not egm_alive:
            self._rapid_retreat = threading.Thread(target=self._retreat_by_rapid, daemon=True)
            self._rapid_retreat.start()

    def _retreat_plan(self):
        """drivers/retreat.py's line from the commanded pose: (start pose, direction, periods,
        period done)."""
        T = K.tool_pose(self._q_cmd, self.flange_T_tip)
        if self._distrust_wrench:  # a status fault: the newest sample is the one not to be trusted
            w = self._trusted
        else:
            batch = self.ft.latest(1)
            w = batch.wrench[-1] if len(batch.t) else None
        f_env = None if w is None else T[:3, :3] @ self.tip_R_sensor @ w[:3]  # the load on the tool, {B}
        return T, retreat_direction(f_env), max(1, int(math.ceil(RETREAT_M / (RETREAT_SPEED_M_S * self.dt)))), 0

    def _retreat_by_rapid(self) -> None:
        try:
            st = self.rapid.state()
            if not st.can_start:
                self._retreated = (f"no retreat: the controller is in {st.ctrlstate}, {st.opmode}; "
                                  "free the finger by hand")
                return
            self.rapid.run("retreat")
            started = self.rapid.wait_execution("running", 2.0) or self.rapid.command() == "idle"
            done = started and self.rapid.wait_execution("stopped", 10.0) and self.rapid.command() == "idle"
            self._retreated = ("retreated through RAPID's retreat command" if done
                              else "RAPID's retreat was started but not seen to finish")
        except DriverError as e:
            self._retreated = f"no retreat: {e}"

    # ---- Robot --------------------------------------------------------------------------
    def _raise_fault(self) -> None:
        if self._fault is not None:
            raise type(self._fault)(str(self._fault))

    def _require_ft(self) -> None:
        self._raise_fault()
        if self.ft.samples_received == 0 or not self.watch_wrench:
            raise SensorTimeoutError("the F/T sensor is not streaming and tared yet: the arm does not move unwatched")
        if self._thread is None or not self._thread.is_alive():
            raise DriverError("the EGM loop is not running")

    def _wait_cycles(self, n: int = 1) -> None:
        with self._cv:
            target = self._cycle + n
            while self._cycle < target and self._fault is None:
                if not self._cv.wait(timeout=2 * self.limits.egm_timeout_s + 0.5):
                    if self._fault is None and not (self._thread and self._thread.is_alive()):
                        raise DriverError("the EGM loop ended without a fault")
            self._view = self._done or self._fb
        self._raise_fault()

    # The session sees the arm as of its last call (servo, a move, stop), as in the sim, where
    # nothing moves between calls: joint_state() and tool_pose() then describe the same message.
    def joint_state(self) -> JointState:
        fb = self._view or self._fb
        return JointState(t=fb.tm_ms / 1000.0, q=fb.q.copy(), qd=np.zeros(6))

    def tool_pose(self) -> Pose:
        fb = self._view or self._fb
        # A period's message is asked for its pose 2-3 times (servo's answer, the recorder, mode 2);
        # forward kinematics once per message keeps the client inside its 4 ms period.
        if self._pose_of is None or self._pose_of[0] is not fb:
            self._pose_of = (fb, matrix_to_pose(K.tool_pose_floats(fb.q, self.flange_T_tip)))
        p = self._pose_of[1]
        return Pose(t=p.t.copy(), q_xyzw=p.q_xyzw.copy())

    def servo(self, command: ServoCommand) -> Pose:
        self._require_ft()
        vals = [command.target.t, command.target.q_xyzw, [command.force_N, command.yield_stiffness_N_per_m]]
        if command.force_direction is not None:
            vals.append(command.force_direction)
        if not np.all(np.isfinite(np.concatenate([np.asarray(v, float).ravel() for v in vals]))):
            raise ValueError("servo command with a non-finite value")
        with self._cv:
            self._path, self._cmd = [], command
            self._servoing = True
        self._wait_cycles(1)
        return self.tool_pose()

    def fault_retreat(self) -> str:
        return self._retreated

    def retreat(self, reason: str) -> str:
        """As a fault does (the EGM loop runs the retreat, a period at a time), for reason; returns
        once the retreat has ended, saying how it went."""
        self._latch(DriverError(reason), egm_alive=self._thread is not None and self._thread.is_alive())
        t_end = time.monotonic() + RETREAT_M / RETREAT_SPEED_M_S + 2.0
        while time.monotonic() < t_end:
            if self._retreat is None and not (self._rapid_retreat and self._rapid_retreat.is_alive()):
                break
            time.sleep(self.dt)
        return self._retreated or "no retreat: the arm held where it was"

    def stop(self) -> None:
        """Hold at the last target sent, at most one period ahead of the arm (a fault's
        retreat still runs)."""
        with self._cv:
            self._path, self._cmd = [], None  # the loop holds the last target it sent
            self._view = self._fb

    def _run_path(self, qs: list[np.ndarray]) -> None:
        self._require_ft()
        with self._cv:
            self._cmd, self._path, self._servoing = None, list(qs), False
        while True:
            self._wait_cycles(1)
            with self._cv:
                if not self._path:
                    break
        self._wait_cycles(int(0.2 * self.servo_rate_hz))  # settle, like the sim's
        # A controller's joints trail its targets (EGM's filter: tens of ms); a move ends where
        # they have arrived, so that the pose it reports is the one the next command starts from.
        # Judged on the message the caller will see (joint_state(): the view _wait_cycles took), not
        # the loop's newest: under load the loop runs ahead of the view between two checks.
        def off() -> float:
            return float(np.max(np.abs(self.joint_state().q - self._q_cmd)))
        for _ in range(int(SETTLE_MAX_S * self.servo_rate_hz) + 1):
            if off() <= SETTLED_RAD:
                return
            self._wait_cycles(1)
        if off() <= SETTLED_RAD:
            return
        raise DriverError(f"the arm did not reach the move's end within {0.2 + SETTLE_MAX_S:g} s: joints "
                          f"{np.degrees(off()):.3f} deg off (the controller's EGM filter or gain far slower than its "
                          "profile?)")

    def _timed(self, qs: list[np.ndarray], q0: np.ndarray, joint_speed: float | None,
               tool_speed: float | None) -> list[np.ndarray]:
        """Resample the waypoints (joint angles, first after q0) into one target a period, no
        joint faster than joint_speed [rad/s] and the tool no faster than tool_speed [m/s] nor
        than the cell's speed limit."""
        v_max = min(tool_speed or np.inf, 0.9 * self.limits.speed_m_s)
        out, prev = [], q0
        for q in qs:
            dq = np.max(np.abs(q - prev))
            dp = np.linalg.norm(K.tool_pose(q, self.flange_T_tip)[:3, 3] - K.tool_pose(prev, self.flange_T_tip)[:3, 3])
            n = max(1, int(math.ceil(max(dq / ((joint_speed or np.inf) * self.dt), dp / (v_max * self.dt),
                                         float(np.max(np.abs(q - prev) / (0.5 * K.MAX_SPEED * self.dt)))))))
            out.extend(prev + (q - prev) * (k / n) for k in range(1, n + 1))
            prev = q
        return out

    def move_to(self, target: Pose, speed: float) -> None:
        self._raise_fault()
        q0 = self._q_cmd.copy()
        T0, T1 = K.tool_pose(q0, self.flange_T_tip), pose_to_matrix(target)
        n = max(1, int(math.ceil(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / 0.002)))
        from scipy.spatial.transform import Rotation, Slerp
        rots = Slerp([0, 1], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
        qs, seed = [], q0
        for s in np.linspace(0, 1, n + 1)[1:]:
            T = np.eye(4)
            T[:3, :3] = rots([s]).as_matrix()[0]
            T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
            seed = _ik(T, self.flange_T_tip, seed)
            self._check_box(T[:3, 3])
            qs.append(seed)
        self._run_path(self._timed(qs, q0, None, speed))

    def move_joints(self, q: np.ndarray, speed: float) -> None:
        self._raise_fault()
        q = checked_joint_move(q, speed)
        q0 = self._q_cmd.copy()
        legs = [q0 + (q - q0) * (k / 50) for k in range(1, 51)]
        for qk in legs:
            self._check_box(K.tool_pose(qk, self.flange_T_tip)[:3, 3])
        self._run_path(self._timed(legs, q0, speed, None))

    def _check_box(self, p: np.ndarray) -> None:
        if np.any(p < self.limits.workspace_min) or np.any(p > self.limits.workspace_max):
            raise UnreachableError(f"the path passes {np.round(p, 3).tolist()} m, outside the cell's workspace "
                                   f"{self.limits.workspace_min.tolist()}..{self.limits.workspace_max.tolist()}")



def _ik(T, flange_T_tip, seed):
    try:
        return K.inverse(T, flange_T_tip, seed)
    except K.OutOfReach as e:
        raise UnreachableError(str(e)) from None
    except K.OutOfLimits as e:
        raise JointLimitError(str(e)) from None


def _ik_servo(T, flange_T_tip, q, dt):
    try:
        return K.servo_step(T, flange_T_tip, q, dt)
    except K.OutOfReach as e:
        raise UnreachableError(str(e)) from None
    except K.OutOfLimits as e:
        raise JointLimitError(str(e)) from None
    except K.TooFast as e:
        raise SafetyLimitError(str(e)) from None
