"""A scripted press-and-pull in the sim cell, recorded in the trial format (no planner yet):
fixed press on the top face a from the near edge, arc about the known edge at 5 mm/s with the
finger's orientation world-fixed and the press held by admittance, stop when the balancing
moment falls to eta of its peak, return along the arc, retract."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from core.interfaces import ServoCommand
from core.models.frames import pivot_R_base_from_axis, wrench_on_object
from core.models.so3 import rot_about_unit_axis
from core.models.tool_gravity import untare_orientation_change
from core.trial.records import (
    SCHEMA,
    STATE_HOLD,
    STATE_PRESS,
    STATE_PULL,
    STATE_RETRACT,
    STATE_RETURN,
    FtStream,
    PoseStream,
)
from drivers.errors import DriverError
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot, matrix_to_pose
from drivers.sim.world import SimWorld
from scenes.cell import PlacedObject

DOWN = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # flange x (the finger) along -z_B


@dataclass(frozen=True)
class PressPull:
    press_N: float = 10.0
    a: float = 0.012  # press point from the edge into the footprint [m]
    speed: float = 0.005  # fingertip speed on the arc [m/s]
    eta: float = 0.1
    max_tilt_rad: float = math.radians(25)
    # Turn the finger with the object (the paper's alternative): the rigid sphere then stays put
    # on the top face instead of skidding ~r*theta across it, at the cost of tool-gravity
    # compensation (meta.json "tool").
    pitch_with_arc: bool = True


class Recorder:
    """F/T at the sensor's rate, pose at the servo rate, with the controller state; each state
    change is logged with the sim clock, the wall clock and the wall time spent in the physics
    (the sim benchmark's phases)."""

    def __init__(self, world: SimWorld, robot: SimRobot, ft: SimForceTorque):
        self.world, self.robot, self.ft = world, robot, ft
        self.t_ft, self.w_ft, self.t_pose, self.pose = [], [], [], []
        self.clock: list[tuple[int, float, float, float]] = []  # (state, sim [s], wall [s], physics wall [s])
        self.state = STATE_PRESS

    @property
    def state(self) -> int:
        return self._state

    @state.setter
    def state(self, s: int) -> None:
        self._state = s
        self.mark(s)

    def mark(self, label) -> None:
        """Log an event (a state, or a label such as "touch") with the clocks."""
        self.clock.append((label, self.world.time, time.perf_counter(), self.world.physics_wall_s))

    def sample(self) -> np.ndarray:
        b = self.ft.read()
        self.t_ft += list(b.t)
        self.w_ft += list(b.wrench)
        p = self.robot.tool_pose()
        self.t_pose.append(self.world.time)
        self.pose.append((*p.t, *p.q_xyzw, self.state))
        return b.wrench

    def streams(self) -> tuple[FtStream, PoseStream]:
        P = np.array(self.pose)
        t0 = self.t_ft[0]
        return (FtStream(np.array(self.t_ft) - t0, np.array(self.w_ft)),
                PoseStream(np.array(self.t_pose) - t0, P[:, :3], P[:, 3:7], P[:, 7].astype(int)))


def tip_pose(p: np.ndarray, R: np.ndarray = DOWN):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return matrix_to_pose(T)


def descend_until_contact(world: SimWorld, robot: SimRobot, ft: SimForceTorque, start: np.ndarray, depth: float,
                          speed: float = 0.01, contact_N: float = 0.5, on_step=None) -> np.ndarray:
    """Lower the fingertip from start [m] by up to depth [m] at speed [m/s] in position mode
    until it presses with contact_N: from there the admittance takes the force up. Returns the
    tool point at contact. on_step() runs after every servo period (a recorder)."""
    down = np.array([0.0, 0.0, -1.0])
    z = 0.0
    while z < depth:
        z += speed / robot.servo_rate_hz
        robot.servo(ServoCommand(tip_pose(start + z * down)))
        if on_step is not None:
            on_step()
        w = ft.latest()
        if len(w.t) and -(world.link_pose(world.ft_joint)[:3, :3] @ w.wrench[-1, :3]) @ down > contact_N:
            return robot.tool_pose().t
    robot.stop()
    raise DriverError(f"no contact within {1e3 * depth:.0f} mm below {np.round(start, 4).tolist()} m")


def run(world: SimWorld, robot: SimRobot, ft: SimForceTorque, obj: PlacedObject, plan: PressPull = PressPull(),
        clock: list | None = None):
    """Returns (FtStream, PoseStream, meta dict of the pivot and tool). clock, if given, receives
    the (state, sim time, wall time, physics wall time) of each phase start and a final (-1, ...)
    at the end."""
    edge_point, axis = obj.near_edge()
    pivot_R_base = pivot_R_base_from_axis(axis)
    x_O = pivot_R_base[0]
    r = world.settings.tool.tip_radius
    contact = edge_point - plan.a * x_O + np.array([0, 0, obj.spec.top_height])
    rest = contact + np.array([0, 0, r])
    robot.move_to(tip_pose(rest + [0, 0, 0.04]), 0.05)
    ft.tare()
    ft.start()
    rec = Recorder(world, robot, ft)
    press = np.array([0.0, 0.0, -1.0])
    dt = 1.0 / robot.servo_rate_hz
    touch = descend_until_contact(world, robot, ft, rest + [0, 0, 0.04], 0.05, on_step=rec.sample)
    rec.mark("touch")
    for _ in range(int(0.5 * robot.servo_rate_hz)):
        robot.servo(ServoCommand(tip_pose(touch), press, plan.press_N))
        rec.sample()
    rec.state = STATE_HOLD
    for _ in range(int(1.0 * robot.servo_rate_hz)):
        robot.servo(ServoCommand(tip_pose(touch), press, plan.press_N))
        rec.sample()
    # the arc about the edge, in the tipping plane: fingertip centre relative to the pivot
    q0 = pivot_R_base @ (touch - edge_point)  # the commanded arc starts at the contact target
    R_arc = math.hypot(q0[0], q0[2])
    omega = plan.speed / R_arc

    def on_arc(theta):
        c, s = math.cos(theta), math.sin(theta)
        q = np.array([q0[0] * c + q0[2] * s, q0[1], -q0[0] * s + q0[2] * c])
        return edge_point + pivot_R_base.T @ q

    def finger(theta):
        if not plan.pitch_with_arc:
            return DOWN
        return rot_about_unit_axis(axis, theta) @ DOWN

    tool_weight = world.tool_gravity()
    base_R_sensor_at_tare = world.link_pose(world.ft_joint)[:3, :3]

    def moment(w):
        """Balancing moment about the edge from the latest samples, as the estimator sees it."""
        if len(w) == 0:
            return None
        base_T_sensor = world.link_pose(world.ft_joint)
        R = np.stack([base_R_sensor_at_tare, base_T_sensor[:3, :3]])
        w = untare_orientation_change(np.vstack([np.zeros(6), w.mean(axis=0)]), R, tool_weight["mass"],
                                      np.asarray(tool_weight["com"]), world.settings.gravity)[1:]
        pivot_p_sensor = np.atleast_2d(pivot_R_base @ (base_T_sensor[:3, 3] - edge_point))
        _, tau = wrench_on_object(w, pivot_R_base @ base_T_sensor[:3, :3], pivot_p_sensor)
        return float(tau[0, 1])

    rec.state = STATE_PULL
    theta, peak, recent, step = 0.0, 0.0, [], 0
    while theta < plan.max_tilt_rad:
        theta += omega * dt
        robot.servo(ServoCommand(tip_pose(on_arc(theta), finger(theta)), press, plan.press_N))
        w = rec.sample()
        step += 1
        if step % 4:  # the stop rule at 62.5 Hz: 0.08 mm of arc between looks
            continue
        tau = moment(w)
        if tau is None:
            continue
        recent = (recent + [tau])[-7:]  # a 0.1 s running median: one contact transient is no peak
        level = float(np.median(recent))
        peak = max(peak, level)
        if theta > math.radians(2) and level < plan.eta * peak:
            break
    rec.state = STATE_RETURN
    while theta > -0.002:
        theta -= omega * dt
        th = max(theta, -0.002)
        robot.servo(ServoCommand(tip_pose(on_arc(th), finger(th)), press, plan.press_N))
        rec.sample()
    for _ in range(int(0.3 * robot.servo_rate_hz)):
        robot.servo(ServoCommand(tip_pose(on_arc(-0.002), finger(-0.002)), press, plan.press_N))
        rec.sample()
    rec.state = STATE_RETRACT
    up = robot.tool_pose().t
    for k in range(int(1.5 * robot.servo_rate_hz)):
        robot.servo(ServoCommand(tip_pose(up + [0, 0, min(0.03, 0.02 * k * dt)])))
        rec.sample()
    rec.state = -1
    if clock is not None:
        clock.extend(rec.clock)
    ft_stream, pose_stream = rec.streams()
    tool = world.settings.tool
    meta = {"schema": SCHEMA, "object": obj.spec.name, "gravity": world.settings.gravity, "fingertip_radius": r,
            "tip_T_sensor": {"xyz": [-tool.finger_length, 0.0, 0.0], "qxyzw": [0.0, 0.0, 0.0, 1.0]},
            "pivot": {"point": edge_point.tolist(), "axis": axis.tolist(), "sd_m": 0.001},
            "tool": {**tool_weight, "pad_stiffness": tool.pad_stiffness}}
    return ft_stream, pose_stream, meta
