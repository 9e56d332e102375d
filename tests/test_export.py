"""python -m fgtip.export: a measured object as URDF, MJCF and USD that each simulator loads and
reads back, that tip at the estimated theta* and slide at mu_t m g, with draws from the
posterior; bad input refused in one line."""
from __future__ import annotations

import json
import math
import os
import shutil

import numpy as np
import pytest

from core.trial.reader import read_trial_set
from fgtip.estimator import estimate
from fgtip.export.__main__ import main
from fgtip.export.asset import body, geometry_from_clouds
from fgtip.export.behaviour import check_body, check_files
from fgtip.perception.clouds_file import save_clouds
from fgtip.report import build_report
from fgtip.synth.dataset import synthesize, write_dataset
from fgtip.synth.objects import OBJECTS
from scenes.objects import load_spec
from scenes.show import capture_scene
from tests.helpers import FAST, edit_json, load_json

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A run directory as a session leaves it, made fast: the box's depth clouds from the sim cell
    and a report from synthetic trials over both edges (the estimate is not the point here)."""
    d = tmp_path_factory.mktemp("run")
    save_clouds(str(d / "perception_clouds.npz"), [c for _, _, c in capture_scene(load_spec("box"), (0.45, 0, 0), 0, True)])
    ds = synthesize(OBJECTS["box"], n_trials=2, seed=0, spec=FAST, edges=("near", "far"), x_c_prior_sd=None, width_sd=5e-4)
    write_dataset(ds, str(d))
    ts = read_trial_set(str(d))
    with open(d / "report.json", "w") as f:
        json.dump(build_report(estimate(ts), ts), f)
    return d


@pytest.fixture(scope="module")
def exported(run, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    assert main([str(run), "--samples", "20", "--out", str(out)]) == 0
    return out, load_json(out / "manifest.json"), load_json(run / "report.json")


def test_every_format_the_mesh_the_draws_and_the_manifest_are_written(exported):
    out, man, rep = exported
    for name in ("object.urdf", "object.xml", "object.usda", "meshes/object.obj"):
        assert (out / name).stat().st_size > 0, name
    draws = man["samples"]["draws"]
    assert man["samples"]["n"] == 20 and len(draws) == 20 and man["samples"]["refused"] == 0
    for d in draws:
        assert set(d) >= {"m", "x_c", "z_c", "mu_t", "com", "inertia", "files"}
        for f in d["files"].values():
            assert (out / f).stat().st_size > 0
    est = rep["estimates"]
    assert man["mean"]["m"] == est["m"]["mean"] and man["mean"]["z_c"] == est["z_c"]["mean"]
    # the draws follow the posterior: spread like its SDs, and m and mu_t as correlated as it says
    x = np.array([[d[k] for k in ("m", "x_c", "z_c", "mu_t")] for d in draws])
    for j, k in enumerate(("m", "x_c", "z_c", "mu_t")):
        assert 0.4 < x[:, j].std(ddof=1) / est[k]["sd"] < 1.8, k
    names = rep["covariance"]["names"]
    corr = rep["covariance"]["correlation"][names.index("m")][names.index("mu_t")]
    assert np.sign(np.corrcoef(x[:, 0], x[:, 3])[0, 1]) == np.sign(corr) and abs(corr) > 0.5


def test_the_urdf_round_trips_through_scenes_user_urdf_path(exported):
    out, man, _ = exported
    spec = load_spec(str(out / "object.urdf"))
    m = man["mean"]
    assert spec.m == pytest.approx(m["m"], rel=1e-5) and spec.mu_t == pytest.approx(m["mu_t"], rel=1e-5)
    assert spec.z_c == pytest.approx(m["z_c"], abs=1e-6)
    assert spec.x_c == pytest.approx(m["x_c"], abs=1e-6)  # its near edge: the collision mesh's +x extent
    assert spec.near_edge_x == pytest.approx(man["near_edge_x"], abs=1e-6)
    # and pybullet loads it where the sim cell puts objects, holding what was written
    import pybullet as pb

    from drivers.sim.world import SimWorld
    from scenes.cell import place
    world = SimWorld()
    try:
        placed = place(world, spec, 0.45, 0.0, 0.0)
        info = pb.getDynamicsInfo(placed.body, -1, physicsClientId=world.client)
        assert info[0] == pytest.approx(m["m"], rel=1e-5) and info[1] == pytest.approx(m["mu_t"], rel=1e-5)
        assert np.allclose(sorted(info[2]), np.linalg.eigvalsh(np.array(m["inertia"])), rtol=1e-4)  # its principal moments
    finally:
        world.close()


def test_mujoco_compiles_the_mjcf_and_reads_back_mass_com_inertia_friction(exported):
    import mujoco
    out, man, _ = exported
    model = mujoco.MjModel.from_xml_path(str(out / "object.xml"))
    b = model.nbody - 1
    m = man["mean"]
    assert model.body_mass[b] == pytest.approx(m["m"], rel=1e-5)
    assert np.allclose(model.body_ipos[b], m["com"], atol=1e-6)
    assert np.allclose(np.sort(model.body_inertia[b]), np.linalg.eigvalsh(np.array(m["inertia"])), rtol=1e-4)
    g = model.body_geomadr[b]
    assert model.geom_friction[g][0] == pytest.approx(m["mu_t"], rel=1e-5) and model.geom_priority[g] == 1


def test_usd_opens_with_mass_api_holding_mass_com_and_diagonal_inertia(exported):
    from pxr import Usd, UsdPhysics
    out, man, _ = exported
    stage = Usd.Stage.Open(str(out / "object.usda"))
    prim = stage.GetDefaultPrim()
    api = UsdPhysics.MassAPI(prim)
    m = man["mean"]
    assert prim.HasAPI(UsdPhysics.MassAPI) and prim.HasAPI(UsdPhysics.RigidBodyAPI)
    assert api.GetMassAttr().Get() == pytest.approx(m["m"], rel=1e-6)
    assert np.allclose(api.GetCenterOfMassAttr().Get(), m["com"], atol=1e-6)
    assert np.allclose(sorted(api.GetDiagonalInertiaAttr().Get()), np.linalg.eigvalsh(np.array(m["inertia"])), rtol=1e-5)
    mats = [p for p in stage.Traverse() if p.HasAPI(UsdPhysics.MaterialAPI)]
    assert len(mats) == 1 and UsdPhysics.MaterialAPI(mats[0]).GetStaticFrictionAttr().Get() == pytest.approx(m["mu_t"], rel=1e-6)


def test_in_pybullet_and_mujoco_it_tips_at_theta_star_and_slides_at_mu_m_g(exported):
    out, man, _ = exported
    res = check_files(str(out), man)
    assert [r.simulator for r in res["results"]] == ["pybullet", "mujoco"]
    for r in res["results"]:
        assert abs(r.tip_error_deg) <= 0.5 and abs(r.slide_error) <= 0.03, r.line()


def test_a_draw_tips_at_its_own_theta_star(exported):
    out, man, _ = exported
    d = max(man["samples"]["draws"], key=lambda d: abs(math.atan2(d["x_c"], d["z_c"]) - math.atan2(man["mean"]["x_c"],
                                                                                                   man["mean"]["z_c"])))
    r = check_body("pybullet", str(out / d["files"]["urdf"]), d, d["com"], man["top_height"])
    assert abs(r.tip_error_deg) <= 0.5, r.line()


def test_the_check_fails_a_file_whose_com_is_not_the_estimate(run, tmp_path):
    """The behaviour check can fail: a URDF written with z_c 10 % high, judged against the values."""
    from fgtip.export.asset import Values
    from fgtip.export.urdf import urdf_text
    g = geometry_from_clouds(str(run / "perception_clouds.npz"))
    v = Values(0.676, 0.05, 0.15, 0.156)
    os.makedirs(tmp_path / "meshes")
    g.mesh.export(str(tmp_path / "meshes" / "object.obj"))
    (tmp_path / "wrong.urdf").write_text(urdf_text(body("box", Values(0.676, 0.05, 0.165, 0.156), g), "meshes/object.obj"))
    r = check_body("pybullet", str(tmp_path / "wrong.urdf"), v.as_dict(), [g.e_near - 0.05, 0, 0.15], g.top_height)
    assert r.tip_error_deg < -1.0 and not r.ok


def _bad(run, tmp_path, edit=None, drop=None):
    d = tmp_path / "run"
    shutil.copytree(run, d)
    if drop:
        os.remove(d / drop)
    if edit:
        edit_json(d / "report.json", edit)
    return d


def _unidentified(rep):
    for k in ("m", "x_c", "z_c", "mu_t"):
        rep["estimates"][k] = {"mean": None, "sd": None, "ci95": None, "unit": "", "identified": False}


def _above_top(rep):
    rep["estimates"]["z_c"]["mean"] = 0.45


def _m_a_number(rep):
    rep["estimates"]["m"] = 0.7


def _nan_covariance(rep):
    rep["covariance"]["matrix"][0][0] = float("nan")


@pytest.mark.parametrize("drop, edit, args, expected", [
    ("report.json", None, [], "report.json: missing"),
    ("perception_clouds.npz", None, [], "perception_clouds.npz: missing"),
    (None, _unidentified, [], "estimates.m: not identified"),
    (None, None, ["--inertia", "0.001,0.001,0.003"], "break the triangle inequality"),
    (None, None, ["--inertia", "0.005,-0.005,0.001"], "not positive definite"),
    (None, _above_top, [], "is outside the mesh"),
    (None, None, ["--format", "sdf"], "--format: sdf: not one of"),
    (None, _m_a_number, [], "estimates.m: expected an object with a mean"),
    (None, _nan_covariance, ["--samples", "3"], "covariance: not a finite symmetric"),
    (None, None, ["--format", "usd", "--check"], "writes neither"),
    (None, None, ["--render", "picture.xyz"], "needs a .png path"),
])
def test_bad_input_is_one_line_and_exit_2(run, tmp_path, capsys, drop, edit, args, expected):
    d = _bad(run, tmp_path, edit, drop)
    assert main([str(d), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fgtip.export: ") and expected in err[0], err
    assert not (tmp_path / "out" / "manifest.json").exists()


@pytest.mark.slow  # 11 s: the default tier keeps CI under its 10 minutes
def test_the_replay_of_the_recorded_trials_tips_the_asset_as_recorded_in_both_simulators(run, exported):
    """Both synthetic trials (near, far) replayed on the exported box: each simulator's moment curve
    within the stated tolerance of the other's and of the recorded one, theta* within 0.5 deg."""
    from fgtip.export.replay import TOLERANCE_REL, compare, replay_run
    out, man, _ = exported
    summary = compare(replay_run(str(run), str(out), man), man)
    assert sorted(summary) == [1, 2] and [s["edge"] for s in summary.values()] == ["near", "far"]
    for s in summary.values():
        assert not s["unstable"]
        assert all(v <= TOLERANCE_REL for v in s["rms_rel"].values()), s
        assert all(abs(v - s["theta_star_deg"]["recorded"]) <= 0.5 for v in s["theta_star_deg"].values()), s



def test_a_name_that_is_no_usd_identifier_is_made_one(run, tmp_path):
    """A user's URDF 'blue-mug.urdf' names the object blue-mug; USD prim paths cannot hold '-'."""
    d = _bad(run, tmp_path, edit=lambda rep: rep.update(object="blue-mug"))
    assert main([str(d), "--out", str(tmp_path / "out")]) == 0
    from pxr import Usd
    assert Usd.Stage.Open(str(tmp_path / "out" / "object.usda")).GetDefaultPrim().GetName() == "blue_mug"


def test_the_mean_asset_needs_no_covariance_but_draws_do(run, tmp_path, capsys):
    d = _bad(run, tmp_path, edit=lambda rep: rep.pop("covariance"))
    assert main([str(d), "--out", str(tmp_path / "out")]) == 0
    assert main([str(d), "--out", str(tmp_path / "out2"), "--samples", "2"]) == 2
    assert "covariance: missing or malformed" in capsys.readouterr().err
