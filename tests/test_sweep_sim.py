"""fgtip.sweep in the sim cell: a case's finger friction reaches the cell, and a case under the
paper's rule is executed by the session within the force limits (slow: a whole session)."""
from __future__ import annotations

import pytest

from fgtip.sweep.objects import Params, write_urdf

pytestmark = pytest.mark.sim


MU_T, MU_F = 0.4, 0.35


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    from dataclasses import replace

    from drivers.sim.world import WorldSettings
    from fgtip.session.sim_rig import SimRig
    p = Params(mu_t=MU_T, mu_f=MU_F)
    r = SimRig(write_urdf(p, str(tmp_path_factory.mktemp("obj"))), p.pose(),
               world=replace(WorldSettings(), finger_friction=p.mu_f))
    yield r
    r.close()


def test_the_finger_friction_of_a_case_is_the_sim_cell_s_finger_object_friction(rig):
    import pybullet as pb

    from drivers.sim.world import WorldSettings
    from fgtip.sweep.objects import MU_F_CELL
    assert WorldSettings().finger_friction == MU_F_CELL  # a case at the default is the cell as it is
    w = rig.world
    tip = pb.getDynamicsInfo(w.robot, w.tip_link, physicsClientId=w.client)[1]
    assert tip * MU_T == pytest.approx(MU_F)  # pybullet multiplies the pair's frictions


def test_the_truth_s_z_c_is_the_com_s_height_above_the_table_the_mesh_stands_on(rig):
    import pybullet as pb
    w = rig.world
    com_z = pb.getBasePositionAndOrientation(rig.placed.body, physicsClientId=w.client)[0][2]  # inertial frame
    gt = rig.ground_truth()
    assert gt["z_c"] == pytest.approx(com_z - w.settings.table_height, abs=2e-5)
    assert gt["z_c"] - rig.spec.z_c == pytest.approx(0.99e-3, abs=5e-5)  # the margin lifts it above the URDF's


@pytest.mark.slow
def test_a_case_under_the_paper_s_rule_presses_5_n_then_1_25_times_more_within_f_max(tmp_path):
    from fgtip.sweep.run import run_case
    from fgtip.sweep.spec import Case
    p = Params(m=1.0, mu_t=0.4, mu_f=0.3, H=0.2)  # a slippery finger: 5 N slips
    row = run_case(Case("paper-slip", p, 5, 1, "paper", "paper-slip"), str(tmp_path))
    assert row["outcome"] == "complete", row.get("why")
    rep = __import__("json").load(open(tmp_path / "cases" / "paper-slip" / "session" / "report.json"))
    assert rep["session"]["policy"] == "paper"
    presses = [a["press_N"] for t in rep["trials"] for a in t["press_attempts"]]
    edges = [[a["press_N"] for a in t["press_attempts"]] for t in rep["trials"]]
    assert len(presses) >= 3 and all(e == [round(5 * 1.25 ** k, 4) for k in range(len(e))] for e in edges), edges
    assert max(presses) <= 30.0 and row["violations"] == 0


def test_a_pose_the_sim_cell_refuses_as_out_of_reach_is_an_unreachable_case(tmp_path):
    from fgtip.sweep.run import run_case
    from fgtip.sweep.spec import Case
    row = run_case(Case("far", Params(x=0.62, y=0.45), 1, 1), str(tmp_path))  # beyond the arm
    assert row["outcome"] == "unreachable" and "out of its reach" in row["why"][0], row
