"""python -m scenes.show: the files it writes, and one line on stderr with exit 2 for bad input."""
import os

import numpy as np
import open3d as o3d
import pytest
from helpers import load_json, run_cli

from scenes.objects import load_spec

pytestmark = pytest.mark.sim

TRUTH_KEYS = {"m", "z_c", "x_c", "mu_t", "top_height", "width"}


def test_box_writes_images_cloud_and_truth(tmp_path):
    out = tmp_path / "box"
    p = run_cli("-m", "scenes.show", "box", "--pose", "0.45,0.05,0.2", "--seed", "3", "--out", str(out))
    assert p.returncode == 0, p.stderr
    truth = load_json(out / "truth.json")
    assert set(truth) == TRUTH_KEYS
    assert truth == pytest.approx(load_spec("box").truth())
    for name in ("low", "top"):
        rgb = np.asarray(o3d.io.read_image(str(out / f"{name}.png")))
        assert rgb.shape == (480, 848, 3)
        blue = rgb[:, :, 2].astype(int) - rgb[:, :, 0] > 15  # the box is pale blue, the table grey
        assert blue.sum() > 1000, name
        depth_mm = np.asarray(o3d.io.read_image(str(out / f"{name}_depth.png")))
        assert depth_mm.dtype == np.uint16 and 0 < (depth_mm > 0).mean() < 1
    cloud = np.asarray(o3d.io.read_point_cloud(str(out / "cloud.ply")).points)
    assert len(cloud) > 100000
    # In {B}: the table at z ~ 0, and the box's top face 0.30 m up around (0.45, 0.05).
    table = cloud[cloud[:, 2] < 0.05]
    assert abs(np.median(table[:, 2])) < 1e-3 and np.percentile(table[:, 2], 0.5) > -0.03  # SD ~8 mm at 1.2 m
    top = cloud[(np.hypot(cloud[:, 0] - 0.45, cloud[:, 1] - 0.05) < 0.03) & (cloud[:, 2] > 0.2)]
    assert len(top) > 1000 and abs(np.median(top[:, 2]) - 0.30) < 2e-3


NO_INERTIAL = ('<?xml version="1.0"?><robot name="blob"><link name="body"><collision><geometry>'
               '<box size="0.1 0.1 0.1"/></geometry></collision></link></robot>')


@pytest.mark.parametrize("args, expected", [
    (["banana"], "banana: unknown object"),
    (["missing.urdf"], "unreadable URDF"),
    (["garbage.urdf"], "unreadable URDF"),
    (["no_inertial.urdf"], "no <inertial>"),
    (["box", "--pose", "1.35,0,0"], "off the table"),
    (["box", "--pose", "0.9,0,0"], "out of its reach"),
    (["box", "--pose", "0.45,0"], "--pose: expected X,Y,YAW"),
    (["box", "--pose", "a,b,c"], "--pose: expected X,Y,YAW"),
    (["box", "--noise", "loud"], "--noise"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, expected):
    (tmp_path / "garbage.urdf").write_text("<robot><link")
    (tmp_path / "no_inertial.urdf").write_text(NO_INERTIAL)
    args = [os.path.join(tmp_path, a) if a.endswith(".urdf") else a for a in args]
    p = run_cli("-m", "scenes.show", *args, "--out", str(tmp_path / "out"))
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scenes.show: ") and expected in lines[0], p.stderr


def test_missing_out_is_one_line(tmp_path):
    p = run_cli("-m", "scenes.show", "box")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "--out" in p.stderr, p.stderr
