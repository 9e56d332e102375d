"""Sim cell, wrist sensor (issue 3): tare in free space, and the admittance-held press on a
fixed rigid block read back by the sensor."""
import numpy as np
import pybullet as pb
import pytest

from core.interfaces import ServoCommand
from core.models.tool_gravity import gravity_wrench_in_sensor
from core.noise import NoiseModel
from drivers.errors import UnreachableError
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot, matrix_to_pose
from drivers.sim.world import SimWorld

pytestmark = pytest.mark.sim

DOWN = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # flange x (the finger) along -z_B


def above(x, y, z):
    T = np.eye(4)
    T[:3, :3] = DOWN
    T[:3, 3] = (x, y, z)
    return matrix_to_pose(T)


@pytest.fixture()
def cell():
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=0)
    rob = SimRobot(w, ft)
    yield w, ft, rob
    w.close()


def test_tare_in_free_space(cell):
    w, ft, rob = cell
    rob.move_to(above(0.45, 0.05, 0.20), 0.1)
    before = ft.tare()
    carried = w.tool_gravity()["mass"]  # the URDF's links behind the sensor (pybullet: 1 kg if none)
    assert 0.3 < carried < 0.4
    assert abs(before[0]) == pytest.approx(carried * 9.81, rel=0.02)  # and that is what weighs on {S}
    ft.start()
    w.step(500)
    f = ft.read().wrench[:, :3]
    assert len(f) == 250  # 500 Hz
    assert np.linalg.norm(f.mean(axis=0)) < 0.05


def test_press_on_a_fixed_block_holds_the_commanded_force(cell):
    w, ft, rob = cell
    target = above(0.45, 0.0, 0.15)
    rob.move_to(target, 0.1)
    ft.tare()
    ft.start()
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.05, 0.05, 0.05], physicsClientId=w.client)
    pb.createMultiBody(0, col, basePosition=[0.45, 0, 0.15 - 0.01 - 0.05 - 0.002], physicsClientId=w.client)
    press = np.array([0, 0, -1.0])
    for F in (5.0, 10.0, 20.0):
        for _ in range(400):
            rob.servo(ServoCommand(target, press, F))
        ft.read()
        for _ in range(250):
            rob.servo(ServoCommand(target, press, F))
        batch = ft.read()
        base_R_sensor = w.link_pose(w.ft_joint)[:3, :3]
        normal = -(batch.wrench[:, :3] @ base_R_sensor.T) @ press  # force the finger applies, along the press
        assert normal.mean() == pytest.approx(F, rel=0.02)


def test_same_seed_same_numbers_and_noise_off():
    def run(seed, noise):
        w = SimWorld()
        ft = SimForceTorque(w, noise, seed=seed)
        SimRobot(w, ft).move_to(above(0.45, 0.0, 0.2), 0.1)
        ft.start()
        w.step(100)
        out = ft.read().wrench
        w.close()
        return out
    a, b, c = run(3, NoiseModel()), run(3, NoiseModel()), run(4, NoiseModel())
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    clean = run(0, NoiseModel.off())
    assert np.ptp(clean, axis=0).max() < 1e-6  # at rest without noise the reading is constant


def test_readings_in_blocks_are_the_sample_by_sample_readings():
    """The sensor model runs on the samples pending when a reading is asked for: a sensor asked
    after every physics step and one asked once, fed the same loads with the same seed, report
    the same numbers (drift, noise across a 500-row block of draws, quantisation), and latest()
    is the newest of them."""
    w = SimWorld()
    each, block = SimForceTorque(w, NoiseModel(), seed=5), SimForceTorque(w, NoiseModel(), seed=5)
    SimRobot(w, each).move_to(above(0.45, 0.0, 0.2), 0.1)
    each.start(), block.start()
    rows = []
    for _ in range(1200):
        w.step(1)
        rows.append(each.read().wrench)
    newest = block.latest(3)
    a, b = np.vstack(rows), block.read().wrench
    w.close()
    assert a.shape == (600, 6)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(newest.wrench, b[-3:])


def test_a_sample_cut_between_its_time_and_its_load_is_dropped_not_raised(cell):
    """An interrupt (SIGINT) can land in the physics callback between the sample's time and its
    load; the next reading drops that half sample instead of failing on mismatched lengths."""
    w, ft, _ = cell
    ft.start()
    w.step(10)
    ft._pending_t.append(w.time)  # the callback's first append, and no second one
    batch = ft.read()
    assert batch.wrench.shape == (len(batch.t), 6) and len(batch.t) == 5
    w.step(10)
    assert len(ft.read().t) == 5  # the stream goes on


def test_unreachable_move_is_refused_before_moving(cell):
    w, ft, rob = cell
    q0 = rob.joint_state().q
    with pytest.raises(UnreachableError, match="beyond the arm's"):
        rob.move_to(above(0.95, 0.0, 0.2), 0.1)
    np.testing.assert_allclose(rob.joint_state().q, q0, atol=1e-3)


def test_the_servo_yields_along_a_direction_to_zero_force():
    """ServoCommand.yield_directions: pressed sideways against a fixed block, the finger gives way
    until the force along the yield direction is gone; without it, it holds its position."""
    import pybullet as pb

    from core.interfaces import ServoCommand, matrix_to_pose, pose_to_matrix
    from core.noise import NoiseModel
    from drivers.sim.ft_sensor import SimForceTorque
    from drivers.sim.robot import SimRobot
    from drivers.sim.world import SimWorld
    w = SimWorld()
    try:
        ft = SimForceTorque(w, NoiseModel.off())
        robot = SimRobot(w, ft)
        T = pose_to_matrix(robot.tool_pose())
        ft.tare()
        ft.start()
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.02, 0.02, 0.02], physicsClientId=w.client)
        block = pb.createMultiBody(0, box,
                                   basePosition=list(T[:3, 3] + [0.0, 0.0295, 0.0]), physicsClientId=w.client)
        y = np.array([0.0, 1.0, 0.0])
        for _ in range(500):  # pushed 0.5 mm into the block's side along +y
            robot.servo(ServoCommand(matrix_to_pose(T)))
        stiff = -(w.link_pose(w.ft_joint)[:3, :3] @ ft.latest(10).wrench.mean(axis=0)[:3]) @ y
        for _ in range(750):
            robot.servo(ServoCommand(matrix_to_pose(T), yield_directions=(y,)))
        soft = -(w.link_pose(w.ft_joint)[:3, :3] @ ft.latest(10).wrench.mean(axis=0)[:3]) @ y
        assert stiff > 1.0 and abs(soft) < 0.1 * stiff
        assert robot.tool_pose().t[1] < T[1, 3]  # it gave way, away from the block
        k = 2000.0  # a spring about the target: the force settles at k x the offset
        for _ in range(750):
            robot.servo(ServoCommand(matrix_to_pose(T), yield_directions=(y,), yield_stiffness_N_per_m=k))
        spring = -(w.link_pose(w.ft_joint)[:3, :3] @ ft.latest(10).wrench.mean(axis=0)[:3]) @ y
        offset = T[1, 3] - robot.tool_pose().t[1]
        assert 0.1 * stiff < spring < 0.9 * stiff and offset > 0
        assert spring == pytest.approx(k * offset, rel=0.15)
        pb.removeBody(block, physicsClientId=w.client)
    finally:
        w.close()


def test_out_of_contact_the_sensor_carries_the_tools_weight(cell):
    """At a turned wrist the load is the tool's weight at its CoM (tool_gravity), in {S}."""
    w, ft, rob = cell
    T = np.eye(4)
    T[:3, :3] = DOWN @ np.array([[np.cos(0.4), 0, np.sin(0.4)], [0, 1, 0], [-np.sin(0.4), 0, np.cos(0.4)]])
    T[:3, 3] = (0.42, 0.05, 0.25)
    rob.move_to(matrix_to_pose(T), 0.1)
    tool = w.tool_gravity()
    base_R_sensor = w.link_pose(w.ft_joint)[:3, :3]
    expected = gravity_wrench_in_sensor(base_R_sensor.T[None], tool["mass"], np.asarray(tool["com"]), 9.81)[0]
    np.testing.assert_allclose(w.tool_load(), expected, atol=2e-3)


def test_a_frictionless_press_on_a_slanted_face_reads_the_contact_force_and_its_moment(cell):
    """The pad's three springs all load (the face's normal is off every pad axis); with no
    friction the contact force is its normal force alone, which getContactPoints reports
    unambiguously. The moment is about {S} from the contact point on the ball."""
    w, ft, rob = cell
    target = above(0.45, 0.0, 0.15)
    rob.move_to(target, 0.1)
    c = w.client
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.05, 0.05, 0.05], physicsClientId=c)
    face = pb.getQuaternionFromEuler([0.25, -0.35, 0.0])
    normal = np.array(pb.getMatrixFromQuaternion(face)).reshape(3, 3)[:, 2]
    centre = np.array([0.45, 0.0, 0.15]) - 0.0605 * normal
    block = pb.createMultiBody(0, col, basePosition=centre.tolist(), baseOrientation=face, physicsClientId=c)
    pb.changeDynamics(w.robot, w.tip_link, lateralFriction=0.0, physicsClientId=c)
    pb.changeDynamics(block, -1, lateralFriction=0.0, physicsClientId=c)
    press = np.array([0, 0, -1.0])
    for _ in range(600):
        rob.servo(ServoCommand(target, press, 8.0))
    cps = pb.getContactPoints(w.robot, block, linkIndexA=w.tip_link, physicsClientId=c)
    f_on_tip = sum(cp[9] * np.array(cp[7]) for cp in cps)  # normal force on A (the tip), along B -> A
    S = w.link_pose(w.ft_joint)
    tool = w.tool_gravity()
    weight_S = gravity_wrench_in_sensor(S[:3, :3].T[None], tool["mass"], np.asarray(tool["com"]), 9.81)[0]
    p = sum(cp[9] * np.array(cp[5]) for cp in cps) / sum(cp[9] for cp in cps)
    expected = np.concatenate([S[:3, :3].T @ f_on_tip, S[:3, :3].T @ np.cross(p - S[:3, 3], f_on_tip)]) + weight_S
    assert np.linalg.norm(f_on_tip[:2]) > 2.0  # a real lateral load, not only the press
    np.testing.assert_allclose(w.tool_load(), expected, atol=2e-3)
