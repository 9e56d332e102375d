"""One press-and-pull attempt on any driver, recorded in the trial format: from above the press
point down to contact, the press held by the force-regulated servo, the arc about the pivot
watched live - the pull limit, the eta stop on the balancing moment, vision looks for a finger
slip or a table slide, the streaming posterior - then the return along the arc and the retract,
or, when the object did not tip, straight off it. A push-over (press_N None) comes onto a side
face instead and the arc's motion alone pushes the object over its far edge."""
from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from core.errors import FgtipError, Interrupted
from core.interfaces import Pose, ServoCommand, matrix_to_pose, pose_to_matrix
from core.models import irb120 as K
from core.outcomes import ArcStop, Outcome, Verdict
from core.trial.journal import StreamJournal
from core.trial.records import STATE_HOLD, STATE_PRESS, STATE_PULL, STATE_RETRACT, STATE_RETURN, FtStream, PoseStream
from drivers.errors import DriverError
from fgtip.session.live_load import LiveLoad
from fgtip.session.recorder import StreamRecorder
from fgtip.session.rig import Rig
from fgtip.session.slip_check import Look, SlipCheck
from fgtip.streaming import StreamingEstimator
from planner.arc import ArcPlan, EtaStop

TRACKED = ("m", "z_c", "x_c", "mu_t", "theta_star")


@dataclass(frozen=True)
class AttemptSettings:
    joint_speed_rad_s: float = 0.8
    approach_speed_m_s: float = 0.05
    clearance_m: float = 0.12  # the joint move from the park pose ends this far above the approach
    quiet_s: float = 0.5  # out of contact after the tare: the bias window before
    contact_speed_m_s: float = 0.01
    contact_depth_m: float = 0.06  # past the approach: no contact by then is a fault
    contact_ramp_s: float = 0.2
    contact_N: float = 0.5
    contact_window: int = 10  # F/T samples averaged for the contact test (20 ms at 500 Hz)
    ramp_s: float = 0.5  # the press rises to its force over this
    hold_s: float = 1.0
    eta: float = 0.1
    eta_from_deg: float = 2.0  # no eta stop before the arc has turned this far
    # Past the onset the press's own moment arm (a cos theta - h sin theta) turns negative and the
    # finger must hold the object back; the table has shown it holds the peak pull (at the same
    # normal load), not more: the arc stops before the hold-back reaches this share of the peak.
    # Unchecked, an 11 N press on the 0.24 kg heart slid its pivot by 1 mm at 21 deg.
    hold_back_share: float = 0.9
    look_every: int = 4  # servo periods between stop-rule looks: 0.08 mm of arc at 250 Hz
    median_looks: int = 7  # the stop rule's running median: one contact transient is no peak
    return_below_rad: float = 0.002  # the return ends just past the rest angle: the base is down
    settle_s: float = 0.3
    retract_speed_m_s: float = 0.02
    after_s: float = 0.5  # out of contact after the retract: the bias window after
    stream_every: int = 50  # servo periods between posterior updates (5 Hz)
    zc_sd_stop_m: float | None = None  # end the arc early once the streaming SD of z_c is under this
    zc_stop_from_deg: float = 3.0
    # Along the pivot axis the arc's finger is a soft spring, not the stiff arm
    # (ServoCommand.yield_directions): a 0.3 deg error in the perceived axis puts the arc 0.1 mm
    # off the object's motion by 4 deg, which the stiff arm and pad turn into ~1 N along the edge -
    # enough to roll a 0.5 kg bottle 60 mm deep onto a corner. Free (0 N/m) lets a round base
    # swirl (the flashlight's m -3.7 %); 1000 N/m keeps its yaw. None: hold the axis stiffly.
    axis_stiffness_N_per_m: float | None = 1000.0


@dataclass
class AttemptResult:
    """outcome: what the pull met first; stop: why the arc ended."""

    outcome: Outcome
    press_N: float  # commanded [N]
    peak_pull_N: float  # the largest pull along x_O [N]
    theta_reached_rad: float  # the arc's angle at the stop
    stop: ArcStop
    looks: list[Look]
    ft: FtStream | None
    pose: PoseStream | None
    detail: str = ""
    duration_s: float = 0.0  # wall
    track: list = field(default_factory=list)  # (t [s], theta [rad], {name: (mean, sd)}) while tipping
    fault: Exception | None = None


def raised(T: np.ndarray, flange_T_tip: np.ndarray, q_seed: np.ndarray, clearance_m: float,
           steps: int = 30, max_turn_rad: float = math.radians(30.0)) -> tuple[np.ndarray, np.ndarray]:
    """T raised by clearance_m, or by less where the arm does not reach that high (a tall
    object's top): (base_T_tool, its joint angles), followed up the vertical line from q_seed's
    joints at T so that the move back down retraces it into q_seed's configuration. A fresh
    inverse at the raised pose, near the wrist singularity, can land in the other wrist branch:
    the move down then kept it, and the arc planned in the first ran into joint 4's limit 7 deg
    in (the reach map's x 0.62, y 0.06 box). The line stops below a step that would turn a joint
    more than max_turn_rad (through the singularity itself); T itself is the last try."""
    try:
        q = K.inverse(T, flange_T_tip, q_seed)
    except K.IKError as e:
        raise FgtipError(f"the pose above the press point is out of reach: {e}") from None
    best = (T, q)
    for k in range(1, steps + 1):
        up = T.copy()
        up[2, 3] += clearance_m * k / steps
        try:
            q_k = K.inverse(up, flange_T_tip, q)
        except K.IKError:
            break
        if np.abs(q_k - q).max() > max_turn_rad:
            break
        q = q_k
        best = (up, q)
    return best


def _quiet(robot, rec, T, state, seconds):
    for _ in range(int(seconds * robot.servo_rate_hz)):
        robot.servo(ServoCommand(matrix_to_pose(T)))
        rec.sample(state)


def _mean_load(load: LiveLoad, w: np.ndarray, pose: Pose):
    return load.at(w.mean(axis=0), pose) if len(w) else None


def run_attempt(rig: Rig, arc: ArcPlan, press_N: float | None, pull_max_N: float, check: SlipCheck | None = None,
                streaming: StreamingEstimator | None = None, s: AttemptSettings = AttemptSettings(),
                on_look=None, journal: StreamJournal | None = None) -> AttemptResult:
    """The attempt from the park pose (or anywhere above the work) to the retract. press_N: held
    along the approach direction (down onto a top face) by the servo's force regulation; None:
    position control only (a push on a side face). A driver fault stops the arm and the sensor
    and comes back as outcome "aborted" with what was recorded; SIGINT or SIGTERM (Interrupted)
    as outcome "interrupted", the exception in res.fault, for the caller to keep the streams and
    raise it again. journal: the streams on disk as they arrive; closed (all of them on it) on
    return."""
    robot, ft = rig.robot, rig.ft
    t_wall = time.perf_counter()
    rec = StreamRecorder(robot, ft, journal)
    dt = 1.0 / robot.servo_rate_hz
    res = AttemptResult(Outcome.ABORTED, press_N or 0.0, 0.0, 0.0, ArcStop.FAULT, check.looks if check else [], None, None)
    d = arc.approach_dir

    def cmd(T, force=press_N, arc_phase=False):
        yields = (arc.axis,) if arc_phase and s.axis_stiffness_N_per_m is not None else ()
        if press_N is None:
            return ServoCommand(matrix_to_pose(T), yield_directions=yields,
                                yield_stiffness_N_per_m=s.axis_stiffness_N_per_m or 0.0)
        return ServoCommand(matrix_to_pose(T), d, force, yields, s.axis_stiffness_N_per_m or 0.0)
    fed = [0, 0]

    def feed():
        if streaming is None:
            return
        ft_rows, pose_rows = rec.rows(*fed)
        fed[0], fed[1] = len(rec.t_ft), len(rec.pose)
        try:
            post = streaming.feed(ft_rows, pose_rows)
        except (np.linalg.LinAlgError, FgtipError):  # not yet observable: the next rows may make it
            return
        if post is not None:
            est = post.estimates()
            res.track.append((pose_rows[-1, 0], theta, {k: (est[k].mean, est[k].sd) for k in TRACKED if k in est}))

    def hold():
        """One servo period at the arc's current angle with the press held."""
        robot.servo(cmd(arc.pose_at(theta, T_touch), arc_phase=True))
        rec.sample(STATE_PULL)

    theta, T_touch = 0.0, arc.approach
    try:
        robot.move_joints(raised(arc.approach, rig.tool.flange_T_tip, arc.q_approach, s.clearance_m)[1],
                          s.joint_speed_rad_s)
        robot.move_to(matrix_to_pose(arc.approach), s.approach_speed_m_s)
        ft.tare()
        ft.start()
        load = LiveLoad(rig.tool, arc.pivot_point, arc.axis, robot.tool_pose(), rig.gravity)
        _quiet(robot, rec, arc.approach, STATE_PRESS, s.quiet_s)
        touch = _approach(robot, ft, rec, load, arc.approach, d, s)
        T_touch = arc.approach.copy()
        T_touch[:3, 3] = touch
        n_ramp = max(1, int(s.ramp_s / dt))
        for k in range(n_ramp):
            robot.servo(cmd(T_touch, (press_N or 0.0) * (k + 1) / n_ramp))
            rec.sample(STATE_PRESS)
        for _ in range(int(s.hold_s / dt)):
            robot.servo(cmd(T_touch))
            rec.sample(STATE_HOLD)
        radius = float(np.linalg.norm(np.cross(arc.axis, touch - arc.pivot_point)))
        omega = arc.speed_m_s / radius  # [rad/s] the planned speed on the circle the finger is on
        eta, recent, step = EtaStop(s.eta, min_peak=0.0), [], 0
        outcome, stop, detail = Outcome.TIPPED, ArcStop.THETA_MAX, ""
        while theta < arc.thetas[-1]:
            theta = min(theta + omega * dt, arc.thetas[-1])
            robot.servo(cmd(arc.pose_at(theta, T_touch), arc_phase=True))
            w = rec.sample(STATE_PULL)
            step += 1
            if step % s.stream_every == 0:
                feed()
                zc = res.track[-1][2].get("z_c") if res.track else None
                if (s.zc_sd_stop_m and zc and zc[1] is not None and zc[1] < s.zc_sd_stop_m
                        and theta > math.radians(s.zc_stop_from_deg)):
                    stop = ArcStop.ZC_SD
                    break
            if step % s.look_every == 0:
                now = _mean_load(load, w, robot.tool_pose())
                if now is not None:
                    res.peak_pull_N = max(res.peak_pull_N, now.pull_N)
                    if now.pull_N >= pull_max_N:
                        outcome, stop, detail = Outcome.PULL_LIMITED, ArcStop.PULL_LIMIT, (
                            f"the pull reached its {pull_max_N:.0f} N limit at {math.degrees(theta):.1f} deg of arc")
                        break
                    if now.pull_N < -s.hold_back_share * res.peak_pull_N and theta > math.radians(s.eta_from_deg):
                        stop = ArcStop.HOLD_BACK
                        break
                    recent = (recent + [now.moment_Nm])[-s.median_looks:]
                    if eta.update(float(np.median(recent))) and theta > math.radians(s.eta_from_deg):
                        stop = ArcStop.ETA
                        break
            if check is not None and check.due(theta):
                look = look_while_holding(rig, check, theta, hold)
                if on_look:
                    on_look(look)
                if look.verdict in (Verdict.FINGER_SLIPPED, Verdict.TABLE_SLID):
                    outcome, stop, detail = Outcome(look.verdict), ArcStop.VISION, look.detail
                    break
        res.theta_reached_rad = theta
        if outcome == Outcome.TIPPED and check is not None:  # the object is where the arc says, at the stop
            look = look_while_holding(rig, check, theta, hold)
            if on_look:
                on_look(look)
            if look.verdict in (Verdict.FINGER_SLIPPED, Verdict.TABLE_SLID):
                outcome, detail = Outcome(look.verdict), look.detail
        if outcome == Outcome.TIPPED:
            while theta > -s.return_below_rad:
                theta = max(theta - omega * dt, -s.return_below_rad)
                robot.servo(cmd(arc.pose_at(theta, T_touch), arc_phase=True))
                rec.sample(STATE_RETURN)
                if len(rec.pose) % s.stream_every == 0:
                    feed()
            for _ in range(int(s.settle_s / dt)):
                robot.servo(cmd(arc.pose_at(-s.return_below_rad, T_touch), arc_phase=True))
                rec.sample(STATE_RETURN)
        _lift(robot, rec, arc, s)
        res.outcome, res.stop, res.detail = outcome, stop, detail
    except (DriverError, FgtipError) as e:
        robot.stop()
        res.outcome, res.stop, res.fault, res.detail = Outcome.ABORTED, ArcStop.FAULT, e, str(e)
        res.theta_reached_rad = res.theta_reached_rad or theta
    except Exception as e:  # a bug or a library's error mid-contact: stop, keep the streams, say what
        robot.stop()
        res.outcome, res.stop, res.fault = Outcome.ABORTED, ArcStop.FAULT, e
        res.detail, res.theta_reached_rad = f"internal error: {type(e).__name__}: {e}", res.theta_reached_rad or theta
    except Interrupted as e:  # the arm stops here; the caller retreats it once the streams are kept
        robot.stop()
        res.outcome, res.stop, res.fault, res.detail = Outcome.INTERRUPTED, ArcStop.FAULT, e, str(e)
        res.theta_reached_rad = res.theta_reached_rad or theta
    except BaseException:
        robot.stop()
        raise
    finally:
        ft.stop()
        if journal is not None:
            journal.close()
    if rec.t_ft and rec.pose:
        res.ft, res.pose = rec.streams("attempt")
    res.duration_s = time.perf_counter() - t_wall
    return res


def look_while_holding(rig: Rig, check: SlipCheck, theta: float, hold) -> Look:
    """One vision look on a worker thread while the rig holds the servo loop at the arc's angle
    with the press at its target (Rig.hold_while); the arc goes on once the verdict is in."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="vision-look") as pool:
        look = pool.submit(check.look, theta, rig.robot.joint_state().q)
        rig.hold_while(look, hold)
        return look.result()


def _approach(robot, ft, rec: StreamRecorder, load: LiveLoad, start: np.ndarray, d: np.ndarray,
              s: AttemptSettings) -> np.ndarray:
    """Move the finger from start along d until it presses with contact_N; the ball centre's
    commanded position there. The speed ramps up over contact_ramp_s (a step to full speed
    shakes the tool's own mass onto the sensor: 0.3 kg x 2.5 m/s^2 reads as a 0.8 N contact) and
    the force is the mean of the last contact_window samples. DriverError when nothing is
    touched within contact_depth_m."""
    T = start.copy()
    z, v, dt = 0.0, 0.0, 1.0 / robot.servo_rate_hz
    while z < s.contact_depth_m:
        v = min(s.contact_speed_m_s, v + s.contact_speed_m_s * dt / s.contact_ramp_s)
        z += v * dt
        T[:3, 3] = start[:3, 3] + z * d
        robot.servo(ServoCommand(matrix_to_pose(T)))
        rec.sample(STATE_PRESS)
        now = _mean_load(load, ft.latest(s.contact_window).wrench, robot.tool_pose())
        if now is not None and float(now.base_f @ d) > s.contact_N:
            return T[:3, 3].copy()
    robot.stop()
    raise DriverError(f"no contact within {1e3 * s.contact_depth_m:.0f} mm of the approach at "
                      f"{np.round(start[:3, 3], 4).tolist()} m: the face is not where vision put it")


def _lift(robot, rec: StreamRecorder, arc: ArcPlan, s: AttemptSettings) -> None:
    """Straight off the object (against the approach: up off a top face, back from a side face)
    to the arc's retract distance, then quiet: the bias window after."""
    now = robot.tool_pose()
    T = pose_to_matrix(now)  # as the finger is: after a failure it may be turned part of the arc
    d = arc.approach_dir
    start = T[:3, 3].copy()
    travel = max(float((start - arc.retract[:3, 3]) @ d), 0.01)  # at least 1 cm off
    dt = 1.0 / robot.servo_rate_hz
    done = 0.0
    while done < travel:
        done = min(travel, done + s.retract_speed_m_s * dt)
        T[:3, 3] = start - done * d
        robot.servo(ServoCommand(matrix_to_pose(T)))
        rec.sample(STATE_RETRACT)
    _quiet(robot, rec, T, STATE_RETRACT, s.after_s)
