"""IRB120 model: forward kinematics against the generated URDF in pybullet, IK round trips,
and refusals with clear reasons."""
import math

import numpy as np
import pybullet as pb
import pytest

from core.models import irb120 as K
from drivers.sim.irb120_urdf import ToolGeometry, irb120_urdf

pytestmark = pytest.mark.sim

TOOL = ToolGeometry()


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "irb120.urdf"
    path.write_text(irb120_urdf(TOOL))
    cid = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=cid)
    links = {pb.getJointInfo(body, i, physicsClientId=cid)[12].decode(): i
             for i in range(pb.getNumJoints(body, physicsClientId=cid))}
    yield cid, body, links
    pb.disconnect(cid)


def link_pose(cid, body, link):
    s = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
    T[:3, 3] = s[4]
    return T


def test_zero_pose_geometry():
    T = K.flange_pose(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.374, 0.0, 0.630], atol=1e-12)
    assert K.WRIST_REACH == pytest.approx(0.58, abs=0.01)  # the data sheet's reach


def test_forward_kinematics_matches_the_urdf(robot):
    cid, body, links = robot
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(K.LOWER, K.UPPER)
        for i in range(6):
            pb.resetJointState(body, i, q[i], physicsClientId=cid)
        np.testing.assert_allclose(link_pose(cid, body, links["link_6"]), K.flange_pose(q), atol=1e-6)
        np.testing.assert_allclose(link_pose(cid, body, links["fingertip"]), K.tool_pose(q, TOOL.flange_T_tip()), atol=1e-6)
        np.testing.assert_allclose(link_pose(cid, body, links["ft_sensor"]), K.tool_pose(q, TOOL.flange_T_sensor()), atol=1e-6)


def test_every_link_has_mass(robot):
    cid, body, links = robot
    masses = [pb.getDynamicsInfo(body, i, physicsClientId=cid)[0] for i in range(-1, pb.getNumJoints(body, physicsClientId=cid))]
    np.testing.assert_allclose(masses[1:7], K.LINK_MASSES[1:])  # a fixed base reads 0 in pybullet
    assert all(0 < m < 1.0 for m in masses[7:])  # sensor, finger, tip: none at pybullet's 1 kg default


def test_jacobian_against_finite_differences():
    rng = np.random.default_rng(2)
    tool = TOOL.flange_T_tip()
    q = rng.uniform(K.LOWER, K.UPPER) * 0.7
    J = K.jacobian(q, tool)
    eps = 1e-7
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = eps
        e = K.pose_error(K.tool_pose(q, tool), K.tool_pose(q + dq, tool)) / eps
        np.testing.assert_allclose(J[:, i], e, atol=1e-5)


def test_inverse_kinematics_round_trip_inside_limits():
    rng = np.random.default_rng(3)
    tool = TOOL.flange_T_tip()
    for _ in range(25):
        q = rng.uniform(K.LOWER * 0.85, K.UPPER * 0.85)
        q[5] = rng.uniform(-3, 3)
        T = K.tool_pose(q, tool)
        q2 = K.inverse(T, tool, seed=q + rng.normal(0, 0.15, 6))
        np.testing.assert_allclose(K.tool_pose(q2, tool), T, atol=1e-5)
        assert np.all(q2 >= K.LOWER) and np.all(q2 <= K.UPPER)


def test_finger_down_over_the_table_is_reachable():
    tool = TOOL.flange_T_tip()
    T = np.eye(4)
    T[:3, :3] = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # flange x (the finger) pointing down
    T[:3, 3] = (0.45, 0.05, 0.32)
    q = K.inverse(T, tool, seed=np.array([0.1, 0.3, 0.3, 0.0, 0.9, 0.0]))
    np.testing.assert_allclose(K.tool_pose(q, tool), T, atol=1e-5)


def test_unreachable_and_joint_limit_refusals():
    tool = TOOL.flange_T_tip()
    far = np.eye(4)
    far[:3, 3] = (0.9, 0.0, 0.3)
    with pytest.raises(K.OutOfReach, match="beyond the arm's"):
        K.inverse(far, tool, seed=np.zeros(6))
    # Right behind the base: needs joint 1 at 180 deg, past its 165 deg limit.
    q = np.array([math.radians(179), 0.3, 0.2, 0.0, 0.5, 0.0])
    behind = K.tool_pose(q, tool)
    with pytest.raises(K.OutOfLimits, match="joint_1"):
        K.inverse(behind, tool, seed=q)


def test_the_plain_float_kinematics_match_joint_frames_and_jacobian():
    rng = np.random.default_rng(4)
    flange_T_tip = np.eye(4)
    flange_T_tip[:3, 3] = (0.1333, 0.0, 0.0)
    for q in [np.zeros(6), *rng.uniform(K.LOWER, K.UPPER, size=(20, 6))]:
        T, J = K.tool_pose_and_jacobian(q, flange_T_tip)
        np.testing.assert_allclose(T, K.joint_frames(q)[-1] @ flange_T_tip, atol=1e-12)
        np.testing.assert_allclose(K.tool_pose_floats(q, flange_T_tip), K.joint_frames(q)[-1] @ flange_T_tip, atol=1e-12)
        np.testing.assert_allclose(J, K.jacobian(q, flange_T_tip), atol=1e-12)


def test_servo_step_tracks_a_small_move_and_refuses_a_joint_limit():
    flange_T_tip = np.eye(4)
    q = np.array([0.0, 0.35, 0.35, 0.0, 0.87, 0.0])
    target = K.tool_pose(q, flange_T_tip)
    target[:3, 3] += (2e-5, -1e-5, 1e-5)  # one 4 ms servo period at 5 mm/s
    q1 = K.servo_step(target, flange_T_tip, q)
    assert np.linalg.norm(K.tool_pose(q1, flange_T_tip)[:3, 3] - target[:3, 3]) < 1e-8
    near = q.copy()
    near[4] = K.UPPER[4] - 1e-6
    beyond = K.tool_pose(near + np.r_[0, 0, 0, 0, 1e-4, 0], flange_T_tip)
    with pytest.raises(K.IKError):
        K.servo_step(beyond, flange_T_tip, near)


def test_servo_step_refuses_to_whip_the_wrist_near_its_singularity():
    flange_T_tip = np.eye(4)
    flange_T_tip[:3, 3] = (0.1333, 0.0, 0.0)
    q = np.array([0.0, 0.35, 0.35, 0.0, 1e-5, 0.0])  # wrist straight: joints 4 and 6 aligned
    target = K.tool_pose(q, flange_T_tip)
    target[:3, 3] += (0.0, 2e-5, 0.0)  # a sideways step the wrist can only make by spinning
    with pytest.raises(K.TooFast, match="joint_"):
        K.servo_step(target, flange_T_tip, q)
