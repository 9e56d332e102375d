"""Reach (issue 16): a pose the arm cannot serve is refused before anything moves at the object,
with where the same object could stand; the region's geometry, moved, is what a perception
there sees."""
from __future__ import annotations

import re

import numpy as np
import pytest

from core.cli import quiet_native_stderr
from fgtip.session.reach import Plans, plan_mode1_push, problems, translated
from fgtip.sweep.objects import Params, write_urdf
from planner.arc import ArcError
from planner.push_plan import PushSettings

pytestmark = pytest.mark.sim


def _rig(tmp_path, x, y=0.0):
    with quiet_native_stderr():
        from fgtip.session.sim_rig import SimRig
        return SimRig(write_urdf(Params(), str(tmp_path / "obj")), (x, y, 0.0))


NEAR_ONLY = PushSettings(faces=("near",))  # a cell that lets Mode 1 push only from the robot's side


def _plans(rig, rest, session, push=NEAR_ONLY):
    s = session.s
    return Plans(rig.tool.flange_T_tip, rig.park_q, rig.tool.fingertip_radius, session.m_range(rest), push, s.arc,
                 s.far_min_tilt_deg, s.planner.max_candidates)


def test_a_pose_out_of_reach_is_refused_before_any_motion_with_where_it_would_be_served(tmp_path):
    from fgtip.session.execute import execute
    from fgtip.session.runner import SessionSettings
    from fgtip.session.trial_dir import SessionDirectory
    rig = _rig(tmp_path, 0.30)  # the near face at 0.25 m: no push finger reaches it from the robot's side
    try:
        q0 = rig.robot.joint_state().q.copy()
        rep, rec = execute(rig, SessionDirectory(str(tmp_path / "s")), SessionSettings(push=NEAR_ONLY), record=False)
        moved = np.abs(rig.robot.joint_state().q - q0).max()
    finally:
        rig.close()
    why = " ".join(rep["session"]["why"])
    assert rep["session"]["status"] == "failed" and rec.push is None and not rec.edges
    assert "cannot be served where it stands: Mode 1's push" in why, why
    assert moved < 1e-3  # the arm stayed at its park pose
    lo, hi = map(float, re.search(r"x (\d\.\d\d)\.\.(\d\.\d\d) m at y", why).groups())
    assert 0.30 < lo <= 0.40 and hi >= 0.60, why  # the pose is outside; the working band is inside


@pytest.mark.slow  # two perceptions and a region search: ~10 s
def test_a_perception_where_the_region_begins_plans_as_the_moved_geometry_did(tmp_path):
    from fgtip.session.runner import Session
    from fgtip.session.trial_dir import SessionDirectory
    rig = _rig(tmp_path, 0.30)
    try:
        session = Session(rig, SessionDirectory(str(tmp_path / "a")))
        rest = session.perceive("at 0.30")
        p = _plans(rig, rest, session)
        assert problems(rest, p)
        xs = [x for x in np.arange(0.31, 0.46, 0.01) if not problems(translated(rest, x - 0.30, 0.0), p)]
    finally:
        rig.close()
    assert xs and xs[0] < 0.42, xs  # a steeper push finger brings the region nearer than today's 45 deg push
    x = xs[0] + 0.02  # inside the region: at its very edge a millimetre of perception decides
    assert not problems(translated(rest, x - 0.30, 0.0), p)
    rig = _rig(tmp_path, x)  # the object really there, perceived afresh
    try:
        session = Session(rig, SessionDirectory(str(tmp_path / "b")))
        rest2 = session.perceive(f"at {x:.2f}")
        assert problems(rest2, _plans(rig, rest2, session)) == []
    finally:
        rig.close()


def test_moving_the_perceived_object_moves_every_point_and_keeps_its_measures(tmp_path):
    from fgtip.session.runner import Session
    from fgtip.session.trial_dir import SessionDirectory
    rig = _rig(tmp_path, 0.45)
    try:
        rest = Session(rig, SessionDirectory(str(tmp_path / "a"))).perceive("at 0.45")
    finally:
        rig.close()
    moved = translated(rest, 0.05, -0.02)
    d = np.array([0.05, -0.02, 0.0])
    assert np.allclose(moved.pivot_point - rest.pivot_point, d) and np.allclose(moved.push_point - rest.push_point, d)
    assert np.allclose(moved.footprint_hull - rest.footprint_hull, d[: rest.footprint_hull.shape[1]])
    assert [(c.h, c.a) for c in moved.press_candidates] == [(c.h, c.a) for c in rest.press_candidates]
    assert np.allclose([c.point - c0.point for c, c0 in zip(moved.press_candidates, rest.press_candidates)], d)
    assert np.allclose(moved.com_xy_mean - rest.com_xy_mean, d[:2])  # the region is said of the object's middle
    assert moved.width == rest.width and np.allclose(moved.pivot_axis, rest.pivot_axis)


def test_where_the_near_face_is_out_of_reach_mode_1_pushes_a_side_face_along_the_pivot_axis(tmp_path):
    from fgtip.session.runner import Session
    from fgtip.session.trial_dir import SessionDirectory
    rig = _rig(tmp_path, 0.30)
    try:
        session = Session(rig, SessionDirectory(str(tmp_path / "a")))
        rest = session.perceive("at 0.30")
        every, near = _plans(rig, rest, session, PushSettings()), _plans(rig, rest, session)
        tip = rig.tool.fingertip_radius
    finally:
        rig.close()
    assert problems(rest, near) and not problems(rest, every)
    face, plan = plan_mode1_push(rest, every)
    assert face in ("left", "right")
    assert abs(plan.direction @ rest.pivot_axis) > 0.999  # along y_O: the side face's normal
    # the box stands square in front of the robot at y 0: its left face (as the robot sees it) is at +y
    side = np.sign(plan.contact[1] - rest.com_xy_mean[1])
    assert side == (1 if face == "left" else -1), (face, plan.contact)
    # the ball a radius (and the plan's millimetre) outside the 100 mm box's side face
    off = (rest.com_xy_mean - plan.contact[:2]) @ plan.direction[:2]
    assert off == pytest.approx(0.05 + tip + 0.001, abs=0.004)
    assert plan_mode1_push(translated(rest, 0.15, 0.0), every)[0] == "near"  # where it reaches, the near face as before
    # the faces are tried in the settings' order; each reason is named when none plans
    right_first = _plans(rig, rest, session, PushSettings(faces=("right", "near")))
    assert plan_mode1_push(translated(rest, 0.15, 0.0), right_first)[0] == "right"
    with pytest.raises(ArcError, match=r"^near face: .*; left face: .*; right face: "):
        plan_mode1_push(translated(rest, 0.46, 0.0), every)  # beyond the arm


def test_push_settings_refuse_faces_that_are_not_the_object_s():
    with pytest.raises(ValueError, match="near, left, right"):
        PushSettings(faces=("near", "lft"))
    with pytest.raises(ValueError):
        PushSettings(faces=())


@pytest.mark.slow  # a push and the way back: ~25 s
def test_the_arm_leaves_a_side_push_the_way_it_came_and_the_object_stays_where_the_push_left_it(tmp_path):
    from fgtip.session.runner import Session
    from fgtip.session.trial_dir import SessionDirectory
    rig = _rig(tmp_path, 0.30, -0.12)
    try:
        session = Session(rig, SessionDirectory(str(tmp_path / "a")))
        rig.robot.move_joints(rig.park_q, 0.8)
        before = session.perceive("at rest")
        session.rec.meta = session.meta(before)
        session.mode1(before)
        assert session.rec.push_face in ("left", "right") and session.rec.push.result == "slid"
        session.leave_push()
        after = session.perceive("after the push")
    finally:
        rig.close()
    moved = after.pivot_point - before.pivot_point
    # the push's own travel (15 mm along y) and no more: a swing to the park pose from just above
    # the push went through the box and threw it 12 cm
    assert abs(moved[0]) < 0.005 and abs(moved[1]) < 0.02, moved
