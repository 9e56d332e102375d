"""Sim cell, objects (issue 3): the paper's objects rest still, and a low horizontal push at
5 mm/s slides them at mu_t m g."""
import math

import numpy as np
import pytest

from core.interfaces import ServoCommand
from core.noise import NoiseModel
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot, matrix_to_pose
from drivers.sim.world import SimWorld
from scenes.cell import CONTACT_MARGIN_M, object_pose, place, yaw_change
from scenes.objects import PAPER, ObjectError, load_spec

pytestmark = pytest.mark.sim

# The push finger points 45 deg down at the object: wrist and forearm stay behind and above it.
C = S = 0.5 ** 0.5
PUSH = np.array([[C, 0, S], [0, 1, 0], [-S, 0, C]])


def tip_at(p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = PUSH, p
    return matrix_to_pose(T)


@pytest.mark.parametrize("name", sorted(PAPER))
def test_object_rests_still(name):
    w = SimWorld()
    spec = load_spec(name)
    obj = place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)  # settle onto the collision margin
    T0 = object_pose(w, obj)
    assert abs(T0[2, 3]) < 2e-3  # on the table, not sunk or floating
    w.step(1000)
    T1 = object_pose(w, obj)
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=5e-4)
    assert abs(yaw_change(T0, T1)) < math.radians(0.2)
    w.close()


@pytest.mark.parametrize("name,rest", [("heart", CONTACT_MARGIN_M), ("box", 0.0)])  # a mesh, a primitive
def test_a_mesh_rests_on_the_contact_margin_a_box_primitive_on_the_table(name, rest):
    w = SimWorld()
    spec = load_spec(name)
    obj = place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    assert object_pose(w, obj)[2, 3] == pytest.approx(rest, abs=5e-5)
    w.close()


@pytest.mark.parametrize("name", sorted(PAPER))
def test_low_push_slides_at_mu_m_g(name):
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=1)
    rob = SimRobot(w, ft)
    spec = load_spec(name)
    edge_x = 0.40
    h, r = 0.013, w.settings.tool.tip_radius  # low on the face (all bases >= 3 cm), clear of the table
    start = np.array([edge_x - r - 0.004, 0.0, h])
    rob.move_to(tip_at(start + [-0.05, 0, 0.05]), 0.1)
    rob.move_to(tip_at(start), 0.05)
    obj = place(w, spec, edge_x + spec.near_edge_x, 0.0, 0.0)  # after the approach: it cannot be hit
    w.step(300)
    ft.tare()
    ft.start()
    v, dt = 0.005, 1 / rob.servo_rate_hz
    forces = []
    for k in range(int(5.0 / dt)):  # 25 mm at 5 mm/s
        rob.servo(ServoCommand(tip_at(start + [v * dt * (k + 1), 0, 0])))
        b = ft.read()
        if len(b.t):
            base_R_sensor = w.link_pose(w.ft_joint)[:3, :3]
            forces.append(-(base_R_sensor @ b.wrench[:, :3].mean(axis=0)))  # the finger's force on the object
    f = np.array(forces)[len(forces) // 2:]  # the second half: well past the slip onset
    f_t, f_down = f[:, 0].mean(), -f[:, 2].mean()
    # DESIGN's Mode 1 balance, and (the pad's compliance keeps the finger's vertical friction
    # near zero) the mu_t m g itself
    expected = spec.mu_t * (spec.m * w.settings.gravity + f_down)
    assert f_t == pytest.approx(expected, rel=0.03), (f_t, f_down, expected)
    assert f_t == pytest.approx(spec.mu_t * spec.m * w.settings.gravity, rel=0.03), (f_t, f_down)
    moved = object_pose(w, obj)[0, 3] - (edge_x + spec.near_edge_x)
    assert moved > 0.005  # it slid, not tipped
    w.close()


def test_bad_objects(tmp_path):
    with pytest.raises(ObjectError, match="unknown object"):
        load_spec("teapot")
    bad = tmp_path / "x.urdf"
    bad.write_text("<robot><link name='a'></robot>")
    with pytest.raises(ObjectError, match="unreadable URDF"):
        load_spec(str(bad))
    noinertial = tmp_path / "y.urdf"
    noinertial.write_text("<robot name='y'><link name='a'><contact><lateral_friction value='0.3'/></contact>"
                          "<collision><geometry><box size='0.1 0.1 0.1'/></geometry></collision></link></robot>")
    with pytest.raises(ObjectError, match="no <inertial>"):
        load_spec(str(noinertial))
    w = SimWorld()
    with pytest.raises(ObjectError, match="off the table"):
        place(w, load_spec("box"), 3.0, 0.0, 0.0)
    with pytest.raises(ObjectError, match="out of its reach"):
        place(w, load_spec("box"), 1.2, 0.0, 0.0)
    w.close()


def test_user_urdf_object(tmp_path):
    p = tmp_path / "brick.urdf"
    p.write_text("<robot name='brick'><link name='b'><contact><lateral_friction value='0.35'/></contact>"
                 "<inertial><origin xyz='0.01 0 0.04'/><mass value='1.5'/>"
                 "<inertia ixx='0.003' iyy='0.003' izz='0.003' ixy='0' ixz='0' iyz='0'/></inertial>"
                 "<collision><origin xyz='0 0 0.05'/><geometry><box size='0.12 0.08 0.1'/></geometry></collision></link></robot>")
    s = load_spec(str(p))
    assert (s.m, s.mu_t, s.z_c, s.top_height, s.width) == (1.5, 0.35, 0.04, 0.1, pytest.approx(0.12))
    assert s.x_c == pytest.approx(0.05)  # near edge at x = +0.06, CoM at +0.01
