"""The servo law both arms run (drivers/servo_law.py), against a spring environment."""
import numpy as np
import pytest

from core.interfaces import Pose, ServoCommand
from drivers.servo_law import ServoLaw

pytestmark = pytest.mark.unit

DT = 0.004  # the 250 Hz servo period
DOWN = np.array([0.0, 0.0, -1.0])
AXIS = np.array([0.0, 1.0, 0.0])


def _target():
    return Pose(np.array([0.4, 0.0, 0.2]), np.array([0.0, 0.0, 0.0, 1.0]))


def _run(law, command, force_along_of_T, periods):
    base_T_target = np.eye(4)
    base_T_target[:3, 3] = command.target.t
    T = base_T_target
    for _ in range(periods):
        T = law.base_T_tip(command, base_T_target, DT, lambda d, T=T: force_along_of_T(T, d))
    return T


def test_the_press_settles_at_the_commanded_force_on_a_spring():
    k = 8000.0  # N/m: the pad and contact in series
    surface_z = 0.2  # the target touches the surface: no force until the law pushes in
    def force_along(T, d):
        return float(k * max(0.0, surface_z - T[2, 3]) * (DOWN @ d))  # the finger pushes down on it
    law = ServoLaw()
    T = _run(law, ServoCommand(_target(), force_direction=DOWN, force_N=6.0), force_along, 3000)
    assert force_along(T, DOWN) == pytest.approx(6.0, rel=1e-3)
    assert law.saturations == 0


def test_a_yield_direction_gives_like_a_spring_of_its_stiffness():
    # the environment pushes back along the axis with a constant 1 N: the finger gives until its own
    # spring (yield stiffness x offset) balances it
    def force_along(T, d):
        return float(-1.0 * (AXIS @ d))  # the finger applies -1 N along +y on the environment
    law = ServoLaw()
    cmd = ServoCommand(_target(), yield_directions=(AXIS,), yield_stiffness_N_per_m=1000.0)
    T = _run(law, cmd, force_along, 20000)
    assert T[1, 3] == pytest.approx(1.0 / 1000.0, rel=1e-3)  # 1 N over 1000 N/m = 1 mm, along +y
    assert T[2, 3] == pytest.approx(0.2)  # no press direction: nothing moves along z


def test_an_offset_past_its_bound_is_clipped_and_counted():
    law = ServoLaw(max_offset_m=0.002)
    def no_contact(T, d):
        return 0.0
    T = _run(law, ServoCommand(_target(), force_direction=DOWN, force_N=20.0), no_contact, 500)
    assert T[2, 3] == pytest.approx(0.2 - 0.002)
    assert law.saturations > 0


def test_without_a_press_direction_the_offset_is_dropped():
    law = ServoLaw(offset_m=0.004, yield_offsets_m={0: 0.001})
    T = law.base_T_tip(ServoCommand(_target()), np.eye(4), DT, lambda d: 5.0)
    assert np.allclose(T, np.eye(4))
    assert law.offset_m == 0.0 and law.yield_offsets_m == {}
