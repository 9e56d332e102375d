"""The session's Mode 1 (issue 6, in progress): perception's push point, the planner's push plan, the
push on the sim drivers recorded in the trial format, and the slip force measured from it - only
what the sensors report; the truth is for the comparison."""
import math

import numpy as np
import pytest

from core.noise import NoiseModel
from core.trial.reader import parse_meta
from core.trial.records import STATE_PUSH
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from fgtip.perception.pipeline import perceive
from fgtip.session.mode1 import run_push
from planner.belief import after_push
from planner.push_plan import plan_push
from scenes.cameras import PARK, cell_cameras
from scenes.cell import place
from scenes.objects import load_spec

pytestmark = pytest.mark.sim


def _cell(name, pose):
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=2)
    robot = SimRobot(w, ft, q0=PARK)
    spec = load_spec(name)
    place(w, spec, *pose)
    w.step(300)
    rest = perceive([c.capture() for c in cell_cameras(w, seed=5)])
    tool = w.settings.tool
    meta = parse_meta("session", {
        "schema": "fgtip.trial/1", "gravity": w.settings.gravity, "fingertip_radius": tool.tip_radius,
        "tip_T_sensor": {"xyz": [-tool.finger_length, 0.0, 0.0], "qxyzw": [0.0, 0.0, 0.0, 1.0]},
        "pivot": {"point": rest.pivot_point.tolist(), "axis": rest.pivot_axis.tolist(), "sd_m": 0.002}})
    return w, ft, robot, spec, rest, meta


def _plan(w, robot, rest, stop_scale=1.0):
    V = rest.width * rest.width * rest.top_height  # vision's volume, a box around the footprint
    lever = rest.width - rest.x_c_prior[0]
    plan = plan_push(rest.push_point, rest.push_direction, w.settings.tool.tip_radius, (50 * V, 5000 * V),
                     (lever, rest.x_c_prior[1]), robot.flange_T_tip, PARK)
    if stop_scale != 1.0:
        from dataclasses import replace
        plan = replace(plan, stop_force_N=stop_scale * plan.stop_force_N)
    return plan


@pytest.mark.parametrize("name,pose", [("box", (0.45, 0.03, math.radians(15))), ("heart", (0.47, -0.04, -0.2)),
                                       ("flashlight", (0.45, 0.0, 0.3)),
                                       pytest.param("monitor", (0.50, 0.0, 0.2), marks=pytest.mark.slow)])
def test_the_push_measures_mu_t_m_g_and_the_belief_follows(name, pose):
    w, ft, robot, spec, rest, meta = _cell(name, pose)
    try:
        plan = _plan(w, robot, rest)
        out = run_push(robot, ft, plan, meta)
    finally:
        w.close()
    assert out.result == "slid", out.detail
    truth = spec.mu_t * (spec.m * 9.81 + out.slip.f_down)  # for the comparison only
    assert out.slip.f_t == pytest.approx(truth, rel=0.03)
    assert abs(out.slip.f_t - truth) < 4 * out.slip.f_t_sd + 0.01 * truth
    # the streams are the trial format's: pushing (6), then back off the face (5), out of contact
    assert set(np.unique(out.push.pose.state)) == {STATE_PUSH, 5}
    V = rest.width * rest.width * rest.top_height
    after_push(out.slip.f_t, out.slip.f_t_sd, rest.x_c_prior, (50 * V, 5000 * V), f_down_N=out.slip.f_down)


def test_a_push_that_reaches_its_stop_force_stops_and_says_why():
    w, ft, robot, spec, rest, meta = _cell("box", (0.45, 0.0, 0.0))
    try:
        plan = _plan(w, robot, rest)
        from dataclasses import replace
        out = run_push(robot, ft, replace(plan, stop_force_N=0.5), meta)  # below the box's 1.03 N slide
    finally:
        w.close()
    assert out.result == "stop_force" and out.slip is None
    assert 0.5 < out.peak_N < 1.0 and "a lower bound" in out.detail


class _Faulty:
    """A robot that fails on its 50th servo step, and an F/T that counts its stops."""

    def __init__(self, robot):
        self.robot, self.n, self.stopped = robot, 0, 0
        self.servo_rate_hz = robot.servo_rate_hz

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def servo(self, cmd):
        self.n += 1
        if self.n == 50:
            from drivers.errors import SafetyLimitError
            raise SafetyLimitError("wrist force over the limit")
        return self.robot.servo(cmd)

    def stop(self):
        self.stopped += 1
        self.robot.stop()


def test_a_fault_mid_push_stops_the_arm_and_the_sensor_and_keeps_the_streams():
    w, ft, robot, spec, rest, meta = _cell("box", (0.45, 0.0, 0.0))
    faulty = _Faulty(robot)
    try:
        out = run_push(faulty, ft, _plan(w, robot, rest), meta)
        assert out.result == "fault" and "wrist force" in out.detail and out.slip is None
        assert faulty.stopped == 1
        assert out.push is not None and len(out.push.pose.t) == 49  # what was recorded up to the fault, kept
        ft.read()
        w.step(50)  # time goes on: a stopped sensor streams nothing
        assert ft.read().t.size == 0
    finally:
        w.close()


def test_move_joints_reaches_its_target_and_refuses_one_outside_the_limits():
    from drivers.errors import JointLimitError
    w = SimWorld()
    try:
        robot = SimRobot(w, q0=PARK)
        q = np.array([0.2, 0.3, -0.2, 0.1, 0.8, -0.3])
        robot.move_joints(q, 1.0)
        np.testing.assert_allclose(robot.joint_state().q, q, atol=2e-3)
        with pytest.raises(JointLimitError, match="outside the limits"):
            robot.move_joints(q + [0, 0, 3.0, 0, 0, 0], 1.0)
        with pytest.raises(ValueError, match="positive"):
            robot.move_joints(q, 0.0)
    finally:
        w.close()


def test_the_tool_weight_is_identified_from_the_sensor_in_free_space():
    from fgtip.session.tool_id import identify_tool
    w = SimWorld()
    try:
        ft = SimForceTorque(w, NoiseModel(), seed=3)
        robot = SimRobot(w, ft, q0=PARK)
        got = identify_tool(robot, ft, PARK, np.array([0.0, 0.0, 0.0, 1.0]), w.settings.gravity)
        truth = w.tool_gravity()  # pybullet's masses, for the comparison only
        assert got.mass == pytest.approx(truth["mass"], rel=0.01)
        np.testing.assert_allclose(got.com, truth["com"], atol=0.5e-3)
        assert got.residual_N < 0.02 and got.residual_Nm < 1e-3
        np.testing.assert_allclose(robot.joint_state().q, PARK, atol=2e-3)  # back at park
    finally:
        w.close()
