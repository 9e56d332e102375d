"""meta.json from a typed record (core.trial.writer.meta_json) is what the reader parses back."""
import dataclasses

import numpy as np
import pytest

from core.trial.reader import parse_meta
from core.trial.writer import meta_json

pytestmark = pytest.mark.unit

FULL = {
    "schema": "fgtip.trial/1", "gravity": 9.81, "fingertip_radius": 0.005,
    "tip_T_sensor": {"xyz": [-0.05, 0.0, 0.01], "qxyzw": [0.0, 0.0, 0.0, 1.0]},
    "tool": {"mass": 0.12, "com": [0.0, 0.001, 0.02], "pad_compliance_m_per_N": [1e-4, 3e-4], "skid_frac": [0.0, 0.2]},
    "object": "box",
    "pivot": {"point": [0.4, 0.01, 0.0], "axis": [0.0, 1.0, 0.0], "sd_m": 0.002, "sd_z_m": 0.0005},
    "x_c": {"mean": 0.05, "sd": 0.002}, "width": {"mean": 0.1, "sd": 0.0014},
    "push_base_q_tip": [0.0, 0.7071067811865476, 0.0, 0.7071067811865476],
    "ground_truth": {"m": 0.676, "z_c": 0.15},
    "vision_x_c_prior": {"mean": 0.05, "sd": 0.03},
}


def test_a_full_meta_comes_back_as_written():
    assert meta_json(parse_meta("meta.json", FULL)) == FULL


def test_the_record_survives_the_round_trip():
    m = parse_meta("meta.json", FULL)
    back = parse_meta("meta.json", meta_json(m))
    for f in dataclasses.fields(m):
        a, b = getattr(m, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_allclose(a, b)
        elif f.name == "pivot":
            np.testing.assert_allclose(a.point, b.point)
            assert (a.axis == b.axis).all() and a.sd_xz == b.sd_xz
        else:
            assert a == b, f.name


def test_a_pad_stiffness_and_no_optional_keys():
    d = {k: FULL[k] for k in ("schema", "gravity", "tip_T_sensor", "pivot")}
    d["tool"] = {"mass": 0.0, "com": [0.0, 0.0, 0.0], "pad_stiffness": 1e4}
    out = meta_json(parse_meta("meta.json", d))
    assert out["tool"]["pad_stiffness"] == pytest.approx(1e4, rel=1e-12)
    assert not {"x_c", "width", "fingertip_radius", "ground_truth", "object"} & set(out)


def test_the_session_writes_what_it_measured_and_refuses_what_the_reader_would():
    from types import SimpleNamespace

    from core.errors import TrialFormatError
    from fgtip.session.rig import ToolCalibration
    from fgtip.session.runner import object_meta

    tool = ToolCalibration(np.eye(4), np.array([-0.1, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]), 0.005,
                           mass=0.2, com=np.array([0.0, 0.0, 0.03]), pad_stiffness=7000.0)
    rest = SimpleNamespace(pivot_point=np.array([0.4, 0.0, 0.0]), pivot_axis=np.array([0.0, 1.0, 0.0]),
                           width=0.1, width_sd=0.0014, x_c_prior=(0.05, 0.029))
    truth = {"m": 0.676, "x_c": 0.05, "z_c": 0.15}
    d = meta_json(object_meta(tool, 9.81, rest, 0.002, None, "box", truth))
    assert d["tool"] == {"mass": 0.2, "com": [0.0, 0.0, 0.03], "pad_stiffness": 7000.0}
    assert d["tip_T_sensor"] == {"xyz": [-0.1, 0.0, 0.0], "qxyzw": [0.0, 0.0, 0.0, 1.0]}
    assert d["pivot"] == {"point": [0.4, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "sd_m": 0.002}
    assert d["width"] == {"mean": 0.1, "sd": 0.0014} and "x_c" not in d and d["fingertip_radius"] == 0.005
    assert d["vision_x_c_prior"]["mean"] == 0.05 and d["object"] == "box"
    assert d["ground_truth"]["theta_star"] == pytest.approx(np.arctan2(0.05, 0.15))
    one_pivot = meta_json(object_meta(tool, 9.81, rest, 0.002, (0.05, 0.0), "box", None))
    assert one_pivot["x_c"] == {"mean": 0.05, "sd": 0.0} and "ground_truth" not in one_pivot
    tilted = SimpleNamespace(**{**vars(rest), "pivot_axis": np.array([0.0, 0.9, 0.44])})
    with pytest.raises(TrialFormatError, match="meta.json: pivot.axis is not horizontal"):
        object_meta(tool, 9.81, tilted, 0.002, None, "box", None)
