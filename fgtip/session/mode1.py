"""Mode 1 on any driver: the planned push (planner.push_plan), recorded as the trial format's
push streams (state 6 while pushing, 5 on the way back), and its slip force measured by the
estimation core (fgtip.preprocess.push) - or the reason there is none."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import DataQualityError, Interrupted
from core.interfaces import ForceTorqueSensor, Robot, ServoCommand, matrix_to_pose
from core.models.so3 import matrix_from_quat_xyzw
from core.trial.journal import StreamJournal
from core.trial.records import STATE_PUSH, STATE_RETRACT, ObjectMeta, Push
from drivers.errors import DriverError
from fgtip.preprocess.push import SlipMeasurement, prepare_push
from fgtip.session.recorder import StreamRecorder
from fgtip.settings import EstimatorSettings
from planner.push_plan import PushPlan


@dataclass(frozen=True)
class PushOutcome:
    """result: "slid"; "stop_force" (the push reached its stop force without a slip: mu_t
    (m g + f_down) is only bounded below, by peak_N); "no_slip" (the streams show no slip onset:
    the reason is in detail); "fault" (a driver fault stopped the arm: detail says which, push
    holds what was recorded up to it, or None)."""

    result: str
    slip: SlipMeasurement | None
    peak_N: float  # the largest push force along the push direction [N]
    push: Push | None  # what was recorded, in the trial format
    detail: str = ""
    f_down_at_peak_N: float = 0.0  # the push's downward force on the object at its peak [N]
    interrupt: Interrupted | None = None


def run_push(robot: Robot, ft: ForceTorqueSensor, plan: PushPlan, meta: ObjectMeta,
             settings: EstimatorSettings = EstimatorSettings(), approach_speed_m_s: float = 0.05,
             joint_speed_rad_s: float = 0.8,
             quiet_s: float = 0.5, source: str = "session", journal: StreamJournal | None = None) -> PushOutcome:
    """A joint move above the plan's start, down onto it, tare, hold quiet_s (the bias window before contact), push along
    the plan at its speed until its end or its stop force, go back to the start (the bias window
    after), and measure the slip force. meta: the tool (tip_T_sensor) the wrench is turned with.
    journal: the streams on disk as they arrive; closed (all of them on it) on return."""
    robot.move_joints(plan.q_above, joint_speed_rad_s)  # from the park pose, above the work
    robot.move_to(matrix_to_pose(plan.start), approach_speed_m_s)
    ft.tare()
    ft.start()
    rec = StreamRecorder(robot, ft, journal)
    dt = 1.0 / robot.servo_rate_hz
    R_tip_sensor = matrix_from_quat_xyzw(meta.tip_q_sensor)
    start, end = plan.start[:3, 3], plan.end[:3, 3]
    length = float(np.linalg.norm(end - start))
    steps = int(np.ceil(length / (plan.speed_m_s * dt)))
    peak, f_down, result = 0.0, 0.0, "slid"
    try:
        for _ in range(int(quiet_s / dt)):
            robot.servo(ServoCommand(matrix_to_pose(plan.start)))
            rec.sample(STATE_PUSH)
        for k in range(1, steps + 1):
            T = plan.start.copy()
            T[:3, 3] = start + (end - start) * (k / steps)
            robot.servo(ServoCommand(matrix_to_pose(T)))
            w = rec.sample(STATE_PUSH)
            if len(w):
                base_R_tip = matrix_from_quat_xyzw(np.array(rec.pose[-1][3:7]))
                f_obj = -(base_R_tip @ R_tip_sensor @ w[:, :3].mean(axis=0))  # the finger's force on the object
                if float(f_obj @ plan.direction) > peak:
                    peak, f_down = float(f_obj @ plan.direction), max(0.0, -float(f_obj[2]))
                if peak > plan.stop_force_N:
                    result = "stop_force"
                    break
        here = rec.pose[-1][:3]
        back = int(np.ceil(np.linalg.norm(np.asarray(here) - start) / (4 * plan.speed_m_s * dt)))
        for k in range(1, back + 1):  # off the face, out of contact: the bias window after
            T = plan.start.copy()
            T[:3, 3] = np.asarray(here) + (start - np.asarray(here)) * (k / back)
            robot.servo(ServoCommand(matrix_to_pose(T)))
            rec.sample(STATE_RETRACT)
        for _ in range(int(quiet_s / dt)):
            robot.servo(ServoCommand(matrix_to_pose(plan.start)))
            rec.sample(STATE_RETRACT)
    except DriverError as e:
        robot.stop()  # a fault mid-push: the arm stops where it is (the driver's safety layer retreats)
        ft.stop()
        kept = Push(*rec.streams(f"{source}: push"), source) if rec.t_ft and rec.pose else None
        return PushOutcome("fault", None, peak, kept, str(e), f_down)
    except Interrupted as e:
        robot.stop()
        kept = Push(*rec.streams(f"{source}: push"), source) if rec.t_ft and rec.pose else None
        return PushOutcome("interrupted", None, peak, kept, str(e), f_down, interrupt=e)
    except BaseException:
        robot.stop()
        raise
    finally:
        ft.stop()
        if journal is not None:
            journal.close()
    push = Push(*rec.streams(f"{source}: push"), source)
    if result == "stop_force":
        return PushOutcome(result, None, peak, push, f"the push reached its stop force ({peak:.1f} N) without a "
                           f"slip: mu_t (m g + f_down) > {peak:.1f} N, a lower bound; pushing on might tip the "
                           "object away instead", f_down)
    try:
        slip = prepare_push(push, meta, settings)
    except DataQualityError as e:
        return PushOutcome("no_slip", None, peak, push, str(e), f_down)
    return PushOutcome("slid", slip, peak, push, "", f_down)
