"""Sim cell (issue 3): the same seed gives the same numbers, another seed other numbers, and
noise off gives clean signals."""
import numpy as np
import pytest

from core.interfaces import ServoCommand
from core.noise import NoiseModel
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from scenes import scripted
from scenes.cell import place
from scenes.objects import load_spec

pytestmark = pytest.mark.sim


def press_on_box(seed: int, noise: NoiseModel):
    """1 s in free space after the tare, then a 10 N press on the box's top for 2 s:
    (F/T samples in free space, F/T samples while pressing, tool positions)."""
    w = SimWorld()
    ft = SimForceTorque(w, noise, seed=seed)
    rob = SimRobot(w, ft)
    spec = load_spec("box")
    top = np.array([0.40 + 0.03, 0.0, spec.top_height + w.settings.tool.tip_radius])
    rob.move_to(scripted.tip_pose(top + [0, 0, 0.02]), 0.1)
    place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    ft.tare()
    ft.start()
    w.step(1000)
    free = ft.read().wrench
    poses, down = [], np.array([0, 0, -1.0])
    touch = scripted.descend_until_contact(w, rob, ft, top + [0, 0, 0.02], 0.025,
                                           on_step=lambda: poses.append(rob.tool_pose().t))
    for _ in range(500):  # then 2 s of a 10 N press held by the admittance
        rob.servo(ServoCommand(scripted.tip_pose(touch), down, 10.0))
        poses.append(rob.tool_pose().t)
    pressed = ft.read().wrench
    w.close()
    return free, pressed, np.array(poses)


def test_same_seed_same_numbers_other_seed_other_numbers():
    a = press_on_box(7, NoiseModel())
    b = press_on_box(7, NoiseModel())
    c = press_on_box(8, NoiseModel())
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[1], c[1])


def test_noise_off_gives_clean_signals():
    free, pressed, _ = press_on_box(7, NoiseModel.off())
    noisy_free, noisy_pressed, _ = press_on_box(7, NoiseModel())
    assert np.abs(free).max() < 1e-6  # tared, nothing touching, no noise or drift: zero
    sd = NoiseModel().force_sd
    assert 0.7 * sd < noisy_free[:, :3].std(axis=0).mean() < 1.5 * sd  # noise on is the model's
    # pressing: sample-to-sample jitter is the sensor's noise (sd * sqrt 2) only when noise is on
    f, f_noisy = (np.linalg.norm(x[-250:, :3], axis=1) for x in (pressed, noisy_pressed))  # the last 0.5 s
    assert np.diff(f).std() < 0.1 * sd < np.diff(f_noisy).std()
    assert abs(f.mean() - 10.0) < 0.3  # and the clean press is the commanded one
