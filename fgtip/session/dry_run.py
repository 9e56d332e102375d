"""--dry-run: the first thing to run on a new cell. Connects (done by the rig), says what each
device reports, perceives the object from where the arm stands and plans the push and the first
press-and-pull - without moving anything."""
from __future__ import annotations

import math
import tempfile

import numpy as np

from core.errors import FgtipError
from fgtip.session.reach import plan_mode1_push
from fgtip.session.report import EXIT_FAILED, EXIT_OK
from fgtip.session.runner import Session, SessionSettings, edge_geometry
from fgtip.session.trial_dir import SessionDirectory
from planner.arc import ArcError


def dry_run(rig, s: SessionSettings, say=print) -> int:
    cell = rig.cell
    st = rig.rapid.state()
    say(f"dry run: cell {cell.path}")
    es = rig.robot.stats
    say(f"  controller: {st.ctrlstate}, {st.opmode}, RAPID {st.execution}; EGM answered {es.received} messages on "
        f"UDP {cell.robot.egm_port} ({es.stale} stale, {es.malformed} malformed), in {es.answer_us(0.5):.0f} us "
        f"median, {es.answer_us(0.99):.0f} us at the 99th percentile (the period: {1e6 / rig.robot.servo_rate_hz:.0f} us)")
    q = rig.robot.joint_state().q
    say(f"  arm: joints {np.round(np.degrees(q), 1).tolist()} deg, fingertip "
        f"{np.round(rig.robot.tool_pose().t, 3).tolist()} m; park {np.round(np.degrees(rig.park_q), 1).tolist()} deg"
        + ("" if np.allclose(q, rig.park_q, atol=math.radians(1)) else " (not at park: the arm may be in view)"))
    h = rig.ft.health()
    w = rig.ft.latest(50).wrench
    say(f"  F/T: {h.rate_hz:.0f} Hz, dropped {h.dropped}, saturated {h.saturated}{', ' + h.detail if h.detail else ''}; "
        f"tared load {np.round(w.mean(axis=0), 3).tolist() if len(w) else 'none'}")
    problems = [] if h.ok else [f"F/T: {h.detail or 'not ok'}"]
    with tempfile.TemporaryDirectory() as d:
        session = Session(rig, SessionDirectory(d + "/dry"), s, progress=lambda p, t: say(f"  {p}: {t}"))
        try:
            clouds = rig.capture()
            for c in clouds:
                say(f"  camera {c.serial}: {len(c.points)} points")
            rest = session.perceive("dry run")
            face, plan = plan_mode1_push(rest, session.plans(rest), seed=s.seed)
            say(f"  Mode 1: push on the {face} face at {np.round(plan.contact, 3).tolist()} m along "
                f"{np.round(plan.direction, 3).tolist()}, stop force {plan.stop_force_N:.1f} N")
            session.width = rest.width
            n, why = session.choose_pivots(rest)
            say(f"  pivots: {n} ({why})")
            point, axis, cands = edge_geometry(rest, "near", rest.width)
            for h_, a_, p in cands:
                try:
                    arc = session._arc(point, axis, p, rest)
                except ArcError as e:
                    say(f"  near edge: press point {1e3 * a_:.0f} mm from the edge out of reach: {e}")
                    continue
                say(f"  near edge: press {1e3 * a_:.0f} mm from the edge (h {1e3 * h_:.0f} mm), arc to "
                    f"{math.degrees(arc.thetas[-1]):.0f} deg")
                break
            else:
                problems.append("no near-edge press point within reach")
        except (FgtipError, ArcError) as e:
            problems.append(str(e))
    for p in problems:
        say(f"  problem: {p}")
    say("dry run: nothing moved" + (", ready" if not problems else f", {len(problems)} problem(s)"))
    return EXIT_OK if not problems else EXIT_FAILED
