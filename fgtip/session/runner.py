"""The whole session on a rig: perceive -> Mode 1 push -> perceive -> per trial, a press-and-pull
over the near edge and (two pivots) over the far one, each with the planner's retries -> the
estimate of everything recorded -> the report. Only what the sensors report is used; the rig's
truth goes into the report for comparison."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from core.errors import FgtipError, Interrupted
from core.interfaces import matrix_to_pose, pose_to_matrix
from core.outcomes import EdgeStatus, Outcome
from core.trial.reader import parse_meta
from core.trial.records import Gaussian1, ObjectMeta, Pivot, TrialSet
from core.trial.writer import meta_json, pivot_json
from fgtip.estimator import resolve_priors
from fgtip.perception.errors import PerceptionError
from fgtip.perception.near_face import near_face_point
from fgtip.perception.pipeline import perceive
from fgtip.perception.result import Perception
from fgtip.preprocess.push import SlipMeasurement
from fgtip.session.mode1 import PushOutcome, run_push
from fgtip.session.mode2 import AttemptResult, AttemptSettings, raised, run_attempt
from fgtip.session.reach import Plans, plan_mode1_push
from fgtip.session.reach import problems as reach_problems
from fgtip.session.reach import region as reach_region
from fgtip.session.resume import RecordedSession, RecordedTrial, ResumeError, differs, set_aside
from fgtip.session.rig import Rig, ToolCalibration
from fgtip.session.slip_check import SlipCheck, SlipCheckSettings, edge_rest
from fgtip.session.trial_dir import SessionDirectory
from fgtip.settings import EstimatorSettings
from fgtip.streaming import StreamingEstimator
from planner.arc import ArcError, ArcSettings, plan_longest_arc, press_orientations
from planner.belief import Belief, after_push
from planner.press_planner import PlannerSettings, PressPlanner
from planner.push_over import plan_push_over
from planner.push_plan import PushPlan, PushSettings, push_orientation
from planner.retry import PaperRuleSchedule, RetrySchedule, Stop


@dataclass(frozen=True)
class SessionSettings:
    trials: int = 1
    pivots: int | None = None  # None: two whenever the far edge is reachable and its width seen
    x_c: tuple[float, ...] | None = None  # (mean[, sd]) [m] from the user, instead of vision's prior
    seed: int = 0
    density_kg_m3: tuple[float, float] = (50.0, 5000.0)  # m's prior: vision's volume times this
    pivot_sd_m: float = 0.002  # the vision pivot's SD per tipping-plane component
    far_min_tilt_deg: float = 4.0  # a far arc shorter than this (reach) does not count as reachable
    vision_checks: bool = True
    streaming: bool = True
    max_attempts: int = 6  # per edge, under the planner
    policy: str = "planner"  # the press policy: "planner" (planner.press_planner) or "paper" (planner.retry.PaperRuleSchedule)
    attempt_force_sd_N: float = 0.1  # how well an attempt's peak pull is known, for the belief
    attempt: AttemptSettings = AttemptSettings()
    arc: ArcSettings = ArcSettings()
    planner: PlannerSettings = PlannerSettings()
    estimator: EstimatorSettings = EstimatorSettings()
    slip: SlipCheckSettings = SlipCheckSettings()
    push: PushSettings = PushSettings()


@dataclass
class EdgeRun:
    """One press-and-pull over one edge with its retries; reason: why it did not tip."""

    trial_index: int
    group: int
    edge: str
    status: EdgeStatus = EdgeStatus.NOT_TIPPED
    attempts: list[dict] = field(default_factory=list)
    results: list[AttemptResult] = field(default_factory=list)
    reason: str = ""
    limit_violations: int = 0  # presses the paper's rule asked for beyond the force limits (not made)
    yaw_drift_deg: float | None = None  # the object's true yaw change over this edge (sim): report only


@dataclass
class SessionRecord:
    """What happened, in order; the report is built from it and the trial directory."""

    rests: list[Perception] = field(default_factory=list)
    push: PushOutcome | None = None
    push_face: str | None = None  # which face Mode 1 pushed (fgtip.session.reach.push_faces)
    pivots: int = 1
    pivots_reason: str = ""
    edges: list[EdgeRun] = field(default_factory=list)
    # (name, wall start, wall seconds, what the rig's clocks advanced by in it: Rig.clocks)
    phases: list[tuple[str, float, float, dict[str, float]]] = field(default_factory=list)
    fault: str | None = None
    interrupted: Interrupted | None = None  # SIGINT or SIGTERM ended it (where: `stopped_in`)
    stopped_in: str = ""  # the phase a fault or an interrupt came in, in words
    retreat: str = ""  # how the finger got off the work after an interrupt (Robot.retreat)
    meta: ObjectMeta | None = None


def footprint_area(hull: np.ndarray) -> float:
    """Shoelace area of a convex outline in {B} (x, y) [m^2]."""
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - np.roll(x, -1) @ y))


def object_meta(tool: ToolCalibration, gravity: float, rest: Perception, pivot_sd_m: float,
                x_c: tuple[float, float] | None, name: str, ground_truth: dict | None,
                pivot_sd_z_m: float | None = None) -> ObjectMeta:
    """The session's meta.json record from what it measured: the tool's calibration, perception's
    pivot, width and x_c prior (x_c: the (mean, sd) prior to write, None for none), checked as the
    reader checks it. ground_truth: the sim's, for comparison only. pivot_sd_z_m: the pivot
    height's SD from the table plane (the rig's), None: pivot_sd_m."""
    gt = ground_truth
    return checked(ObjectMeta(
        gravity=gravity, fingertip_radius=tool.fingertip_radius, tip_t_sensor=np.asarray(tool.tip_t_sensor, float),
        tip_q_sensor=np.asarray(tool.tip_q_sensor, float),
        pivot=Pivot(rest.pivot_point, rest.pivot_axis, pivot_sd_m, pivot_sd_z_m),
        x_c=None if x_c is None else Gaussian1(*x_c),
        width=None if rest.width is None else Gaussian1(rest.width, rest.width_sd),
        tool_mass=tool.mass, tool_com=np.asarray(tool.com, float),
        pad_compliance=1.0 / tool.pad_stiffness if tool.pad_stiffness else 0.0,
        ground_truth=None if gt is None else {**gt, "theta_star": math.atan2(gt["x_c"], gt["z_c"])},
        object=name, x_c_fallback=Gaussian1(*rest.x_c_prior)), "meta.json")


def checked(m: ObjectMeta, what: str) -> ObjectMeta:
    """m as the reader will see it (an axis not horizontal, a width <= 0, ... raise
    TrialFormatError naming what): nothing moves on a meta the estimator would refuse."""
    return replace(parse_meta(what, meta_json(m)), edge=m.edge, group=m.group)


def edge_geometry(rest: Perception, edge: str, width: float | None = None
                  ) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float, np.ndarray]]]:
    """(pivot point, axis y_O, press candidates (h, a from that edge, point)) for the near edge, or
    the far one (W along -x_O, the axis reversed so positive turns tip over it; the candidates
    nearest it first). width: the session's W [m] (default this perception's)."""
    cands = [(c.h, c.a, c.point) for c in rest.press_candidates]
    if edge == "near":
        return rest.pivot_point, rest.pivot_axis, cands
    W = rest.width if width is None else width
    if W is None:
        raise FgtipError("the far edge needs the footprint's width, and vision has none")
    far = [(h, W - a, p) for h, a, p in reversed(cands) if W - a > 0]
    return rest.pivot_point - W * rest.x_O, -rest.pivot_axis, far


class Session:
    def __init__(self, rig: Rig, out: SessionDirectory, s: SessionSettings = SessionSettings(),
                 progress=None, recording=None):
        self.rig, self.out, self.s = rig, out, s
        self.progress = progress or (lambda phase, text: None)
        self.recording = recording
        self.planner = PressPlanner(s.planner)
        self.rec = SessionRecord()
        self.slip: SlipMeasurement | None = None
        self.width: float | None = None  # W [m] from the perception after the push: the object's, all session
        self.clouds: list = []  # the newest perception's depth clouds
        self.meta_rest: Perception | None = None  # the perception meta.json was made from
        self.push_plan: PushPlan | None = None  # Mode 1's, once planned: the arm leaves the push the way it came

    # ---- phases ----------------------------------------------------------------------------
    def _phase(self, name: str, fn, *a, **kw):
        t0, c0 = time.perf_counter(), self.rig.clocks()
        try:
            return fn(*a, **kw)
        finally:
            c1 = self.rig.clocks()
            self.rec.phases.append((name, t0, time.perf_counter() - t0, {k: c1[k] - c0[k] for k in c0}))

    def perceive(self, why: str) -> Perception:
        self.rec.stopped_in = f"perceiving the object ({why})"
        clouds = self._phase("perceive", self.rig.capture)
        rest = self._phase("perceive", perceive, clouds)
        self.rec.rests.append(rest)
        self.clouds = clouds  # what the newest perception saw
        self.out.log("perceive", why=why, pivot=rest.pivot_point, axis=rest.pivot_axis, width=rest.width,
                     top_height=rest.top_height, x_c_prior=rest.x_c_prior, notes=list(rest.notes))
        if self.recording:
            self.recording.perception(rest, why, clouds if len(self.rec.rests) == 1 else [])
        w = "no width" if rest.width is None else f"width {1e3 * rest.width:.1f} mm"
        self.progress("perceive", f"{why}: pivot {np.round(rest.pivot_point, 4).tolist()} m, {w}, "
                      f"top {1e3 * rest.top_height:.1f} mm, {len(rest.press_candidates)} press points")
        return rest

    def park(self, via: np.ndarray | None = None) -> None:
        """Up off the work, then a joint move to the park pose (out of the cameras' view). via: the
        pose {B} (4 x 4) a planned approach came down from, its joint move from the park pose checked
        clear of the object: the way back retraces it (a side push's arm stands beside the object, and
        a swing to the park pose from just above the push would go through it)."""
        robot = self.rig.robot
        self.rec.stopped_in = "moving to the park pose"
        up = via if via is not None else raised(pose_to_matrix(robot.tool_pose()), self.rig.tool.flange_T_tip,
                                                robot.joint_state().q, self.s.attempt.clearance_m)[0]
        self._phase("move", robot.move_to, matrix_to_pose(up), self.s.attempt.approach_speed_m_s)
        self._phase("move", robot.move_joints, self.rig.park_q, self.s.attempt.joint_speed_rad_s)

    def leave_push(self) -> None:
        """To the park pose after Mode 1. A side push's arm stands beside the object: back up the
        way it came down. From the near face (the arm between the robot and the object) the way
        up is the attempts'."""
        side = self.push_plan is not None and self.rec.push_face not in (None, "near")
        self.park(via=self.push_plan.above if side else None)

    def m_range(self, rest: Perception) -> tuple[float, float]:
        V = footprint_area(rest.footprint_hull) * rest.top_height
        return self.s.density_kg_m3[0] * V, self.s.density_kg_m3[1] * V

    def x_c_prior(self, rest: Perception) -> tuple[float, float]:
        """(mean, sd) [m]: the user's (an SD of 0: "given", as fgtip.estimate takes it) or vision's."""
        if self.s.x_c is not None:
            return self.s.x_c[0], self.s.x_c[1] if len(self.s.x_c) > 1 else 0.0
        return rest.x_c_prior

    def _x_c_for_planning(self, rest: Perception) -> tuple[float, float]:
        mean, sd = self.x_c_prior(rest)
        return mean, sd or self.s.estimator.x_c_given_sd

    # ---- the session -------------------------------------------------------------------------
    def run(self, resume: RecordedSession | None = None) -> SessionRecord:
        """The session; resume: a stopped one's record - its trials are kept, the rest is run."""
        rig, s = self.rig, self.s
        self.rec.stopped_in = "the first move to the park pose"
        if resume is not None:  # the arm may stand where the stop left it, beside the object: up first
            self.park()
        else:
            self._phase("move", rig.robot.move_joints, rig.park_q, s.attempt.joint_speed_rad_s)
        done: dict[int, RecordedTrial] = {}
        if resume is not None and resume.mode1_ended:
            rest, done = self.resumed(resume)
        else:
            rest = self.perceive("at rest")
            if resume is not None:  # Mode 1 had not ended (or faulted): only the object's check is kept
                self.check_resumed(resume, rest)
            self.rec.meta = self.meta(rest)
            self.out.meta(self.rec.meta, self.clouds)
            if not self.servable(rest):
                return self.rec
            self.mode1(rest)
            if self.rec.fault:
                return self.rec
            self.leave_push()
            rest = self.perceive("after the push")
            self.width = rest.width
            self.rec.pivots, self.rec.pivots_reason = self.choose_pivots(rest)
            self.rec.meta = self.meta(rest)
            self.out.meta(self.rec.meta, self.clouds)
            self.out.log("pivots", n=self.rec.pivots, why=self.rec.pivots_reason)
        self.progress("plan", f"{self.rec.pivots} pivot(s): {self.rec.pivots_reason}")
        for k in range(1, s.trials + 1):
            edges = ("near", "far") if self.rec.pivots == 2 else ("near",)
            for j, edge in enumerate(edges):
                index = (k - 1) * len(edges) + j + 1
                if index in done:  # recorded before the stop
                    self.rec.edges.append(EdgeRun(index, k, edge, EdgeStatus.TIPPED, list(done[index].press_attempts)))
                    continue
                yaw0 = self.rig.object_yaw()  # the truth where the rig has it: for the report only
                run = EdgeRun(index, k, edge)
                self.rec.edges.append(run)  # kept whatever happens in it
                try:
                    self.edge(run, rest)
                    if yaw0 is not None:
                        d = self.rig.object_yaw() - yaw0
                        run.yaw_drift_deg = math.degrees((d + math.pi) % (2 * math.pi) - math.pi)
                    self.park()
                    if not self.rec.fault:
                        rest = self.perceive(f"after trial {index:02d}")
                except FgtipError as e:  # a move, a perception: the session ends, its data kept
                    if run.status != EdgeStatus.FAILED:
                        run.status, run.reason = EdgeStatus.FAILED, str(e)
                    self.rec.fault = self.rec.fault or f"trial {index:02d} ({edge} edge): {e}"
                    self.out.log("fault", index=index, detail=str(e))
                if self.rec.fault:
                    break
            if self.rec.fault:
                break
        self.fall_back_to_one_pivot()
        return self.rec

    def check_resumed(self, resume: RecordedSession, rest: Perception) -> None:
        """ResumeError when rest is not the recorded object where it was; else the stopped run's
        attempts and report go aside (attempts/before_resume_N/), out of the way of those to come."""
        why = differs(resume, rest)
        if why:
            raise ResumeError(f"--resume {resume.path}: {why}; put it back or start a new session")
        self.out.log("resume", set_aside=set_aside(self.out.path))

    def resumed(self, resume: RecordedSession) -> tuple[Perception, dict[int, RecordedTrial]]:
        """Perceive, check the object against the recorded one, and take over what was recorded:
        meta.json (its width, so that both edges' trials share one W), Mode 1's outcome and slip,
        the pivots, the trials that tipped. (the perception, the recorded trials by index)"""
        rest = self.perceive("on resuming")
        self.check_resumed(resume, rest)
        self.rec.meta, self.meta_rest = resume.meta, rest
        m1 = resume.mode1
        self.slip = resume.slip
        self.rec.push_face = m1.get("face")
        self.rec.push = PushOutcome(str(m1.get("result")), resume.slip, float(m1.get("peak_N") or 0.0), resume.push,
                                    str(m1.get("detail") or ""))
        self.width = resume.meta.width.mean if resume.meta.width is not None else rest.width
        self.rec.pivots, self.rec.pivots_reason = resume.pivots or self.choose_pivots(rest)
        if resume.pivots is None:  # stopped before the pivots were chosen: meta.json as they need it
            self.rec.meta = self.meta(rest)
            self.out.meta(self.rec.meta, self.clouds)
            self.out.log("pivots", n=self.rec.pivots, why=self.rec.pivots_reason)
        self.out.log("resume", trials=sorted(resume.trials), pivots=self.rec.pivots)
        self.progress("resume", f"{len(resume.trials)} trial(s) recorded before the stop: {sorted(resume.trials)}")
        return rest, dict(resume.trials)

    def fall_back_to_one_pivot(self) -> None:
        """Two pivots chosen but no far edge tipped: m then needs the x_c prior after all - the
        estimate takes meta.json's vision_x_c_prior (fgtip.estimator.fall_back_to_vision, as it does
        offline for a directory a killed session left) and the report says x_c_source "prior"."""
        if self.rec.pivots != 2 or self.rec.meta.x_c is not None or not self.rec.rests:
            return
        if any(e.edge == "far" and e.status == EdgeStatus.TIPPED for e in self.rec.edges):
            return
        self.rec.pivots_reason += "; no far edge tipped: x_c from the prior"
        self.out.log("pivots", n=1, why="no far edge tipped: x_c from the prior")

    def meta(self, rest: Perception) -> ObjectMeta:
        """meta.json: the tool, the vision pivot (each trial's own in its trial_XX_meta.json),
        the width (two pivots), the x_c prior (one pivot, or the user's), the truth (sim)."""
        rig = self.rig
        self.meta_rest = rest  # the perception meta.json (and perception_clouds.npz) is of
        x_c = self.x_c_prior(rest) if self.s.x_c is not None or self.rec.pivots == 1 else None
        return object_meta(rig.tool, rig.gravity, rest, self.s.pivot_sd_m, x_c, rig.object_name() or "object",
                           rig.ground_truth(), rig.table_plane_sd_m)

    def trial_meta(self, rest: Perception, edge: str) -> ObjectMeta:
        point, axis, _ = edge_geometry(rest, edge, self.width)
        return checked(replace(self.rec.meta, pivot=Pivot(point, axis, self.s.pivot_sd_m, self.rig.table_plane_sd_m),
                               edge=edge), f"{edge} edge")

    def servable(self, rest: Perception) -> bool:
        """The push and a near arc planned before anything moves at the object (fgtip.session.reach);
        when they are not, the session ends here with where the object could stand."""
        p = self.plans(rest)
        bad = self._phase("plan", reach_problems, rest, p)
        if not bad:
            return True
        self.progress("plan", f"not servable where it stands: {bad[0]}; looking for where it would be")
        where = self._phase("plan", reach_region, rest, p)
        self.rec.fault = f"the object cannot be served where it stands: {bad[0]}; this arm serves it with {where}"
        self.out.log("reach", result="unreachable", problems=bad, region=where)
        return False

    def plans(self, rest: Perception) -> Plans:
        """What the reach check and Mode 1's push plan with: the rig's tool and park pose, the settings."""
        s = self.s
        return Plans(self.rig.tool.flange_T_tip, self.rig.park_q, self.rig.tool.fingertip_radius, self.m_range(rest),
                     s.push, s.arc, s.far_min_tilt_deg, s.planner.max_candidates)

    # ---- Mode 1 ------------------------------------------------------------------------------
    def mode1(self, rest: Perception) -> None:
        rig, s = self.rig, self.s
        try:
            face, plan = plan_mode1_push(rest, self.plans(rest), seed=s.seed)
        except ArcError as e:
            self.rec.fault = f"Mode 1: {e}"
            self.out.log("mode1", result="unreachable", detail=str(e))
            return
        self.rec.push_face, self.push_plan = face, plan
        self.progress("mode1", f"push on the {face} face at {np.round(plan.contact, 3).tolist()} m, stop force "
                               f"{plan.stop_force_N:.1f} N")
        meta = self.rec.meta
        self.rec.stopped_in = "Mode 1's push"
        journal = self.out.journal("push", {"result": "running", "stop_force_N": plan.stop_force_N})
        try:
            out = self._phase("mode1", run_push, rig.robot, rig.ft, plan, meta, s.estimator, journal=journal)
        except FgtipError as e:
            journal.close()
            self.rec.fault = f"Mode 1: {e}"
            self.out.log("mode1", result="fault", detail=str(e))
            return
        self.rec.push = out
        if out.result == "slid":
            self.out.push(out.push)
            self.out.discard(journal, "push")
        elif out.push is not None:  # kept, where the estimator does not take it for a slip
            self.out.attempt_push(out.push, {"result": out.result, "peak_N": out.peak_N, "detail": out.detail})
            self.out.discard(journal)
        if out.interrupt is not None:
            self.out.log("mode1", result=out.result, face=face, peak_N=out.peak_N, detail=out.detail)
            raise out.interrupt
        if out.result == "fault":
            self.rec.fault = f"Mode 1: {out.detail}"
        self.slip = out.slip
        self.out.log("mode1", result=out.result, face=face, peak_N=out.peak_N, detail=out.detail,
                     f_t=out.slip.f_t if out.slip else None)
        if self.recording:
            self.recording.push(out)
        if out.slip:
            self.progress("mode1", f"slid: f_t = {out.slip.f_t:.3f} ± {out.slip.f_t_sd:.3f} N at the slip onset")
        else:
            self.progress("mode1", f"{out.result}: {out.detail}")

    # ---- pivots ------------------------------------------------------------------------------
    def choose_pivots(self, rest: Perception) -> tuple[int, str]:
        if self.s.pivots == 1:
            return 1, "--pivots 1"
        if rest.width is None:
            why = "the footprint's width is not seen: " + "; ".join(rest.notes)
        else:
            why = self._far_reach(rest)
            if why is None:
                return 2, "the far edge is reachable"
        if self.s.pivots == 2:
            self.progress("plan", f"two pivots asked for, but {why}")
        return 1, why

    def _far_reach(self, rest: Perception) -> str | None:
        """None when an arc over the far edge is reachable from one of its press points."""
        point, axis, cands = edge_geometry(rest, "far", self.width)
        s = replace(self.s.arc, theta_max_deg=self.s.far_min_tilt_deg)
        errors = []
        for _h, _a, p in cands[: self.s.planner.max_candidates]:
            try:
                self._arc(point, axis, p, rest, s)
                return None
            except ArcError as e:
                errors.append(str(e))
        return "no far press point is within reach: " + (errors[0] if errors else "no press candidates")

    def _arc(self, point, axis, press_point, rest, s: ArcSettings | None = None):
        contact = np.asarray(press_point) + [0.0, 0.0, self.rig.tool.fingertip_radius]
        return plan_longest_arc(point, axis, contact, self.rig.tool.flange_T_tip, self.rig.park_q,
                                press_orientations(rest.x_O), s or self.s.arc,
                                min_theta_rad=math.radians(self.s.far_min_tilt_deg))

    # ---- one edge ----------------------------------------------------------------------------
    def belief(self, rest: Perception, edge: str) -> Belief:
        x_mean, x_sd = self._x_c_for_planning(rest)
        if edge == "far":
            x_mean = self.width - x_mean
        seed = self.s.seed + 17 * len(self.rec.edges)
        if self.slip is not None:
            return after_push(self.slip.f_t, self.slip.f_t_sd, (x_mean, x_sd), self.m_range(rest),
                              f_down_N=self.slip.f_down, seed=seed, g=self.rig.gravity)
        bound = self.rec.push.peak_N if self.rec.push else 0.1
        return after_push(bound, 0.0, (x_mean, x_sd), self.m_range(rest), seed=seed, g=self.rig.gravity,
                          lower_bound=True)

    def attempt(self, run: EdgeRun, rest: Perception, arc, point, axis, press_N: float | None, plan_info: dict):
        """One attempt with the live monitor (vision looks, streaming posterior), recorded."""
        s, index, edge = self.s, run.trial_index, run.edge
        meta = self.trial_meta(rest, edge)
        streaming = None
        if s.streaming:
            # vision's x_c prior when meta.json has none (two pivots): the live posterior of
            # one edge needs a length; the final estimate takes m from both edges instead
            x_c = None if meta.x_c is not None else self._x_c_for_planning(rest)
            priors = resolve_priors(TrialSet("<session>", meta, (), None), s.estimator, x_c=x_c)
            streaming = StreamingEstimator(meta, priors, self.slip, s.estimator, trial_index=index)
        check = (SlipCheck(self.rig.capture, edge_rest(rest, point, axis), self.rig.tool.flange_T_tip, s.slip)
                 if s.vision_checks else None)
        k = len(run.results) + 1
        stem = f"trial_{index:02d}_attempt_{k:02d}"
        self.rec.stopped_in = f"trial {index:02d} ({edge} edge), attempt {k}"
        journal = self.out.journal(stem, {"press_N": round(press_N or 0.0, 4), **plan_info})
        res = self._phase("mode2", run_attempt, self.rig, arc, press_N, s.planner.pull_max_N, check,
                          streaming, s.attempt, on_look=self.recording.look if self.recording else None,
                          journal=journal)
        run.results.append(res)
        run.attempts.append({
            "press_N": round(press_N or 0.0, 4), "outcome": res.outcome.reported(), "planner_outcome": res.outcome,
            **plan_info, "peak_pull_N": res.peak_pull_N, "stop": res.stop,
            "theta_reached_deg": math.degrees(res.theta_reached_rad), "detail": res.detail,
            "looks": [{"theta_cmd_deg": math.degrees(lk.theta_cmd_rad), "verdict": lk.verdict,
                       "tilt_deg": None if lk.vision is None else math.degrees(lk.vision.tilt_rad),
                       "pivot_shift_mm": None if lk.vision is None else 1e3 * lk.vision.pivot_shift_m}
                      for lk in res.looks],
            "wall_s": res.duration_s})
        if self.recording:
            self.recording.attempt(index, k, res)
        live = res.track[-1][2].get("z_c") if res.track else None
        self.progress("mode2", f"trial {index:02d} {edge}: {res.outcome} (stop: {res.stop}, peak pull "
                      f"{res.peak_pull_N:.2f} N, {math.degrees(res.theta_reached_rad):.1f} deg"
                      + (f", live z_c {100 * live[0]:.2f} ± {100 * live[1]:.2f} cm" if live and live[0] is not None else "")
                      + ")" + (f": {res.detail}" if res.detail else ""))
        if res.outcome == Outcome.TIPPED:
            run.status = EdgeStatus.TIPPED
            self.out.trial(index, res.ft, res.pose, {
                "pivot": pivot_json(Pivot(point, axis, s.pivot_sd_m, self.rig.table_plane_sd_m)),
                "edge": edge, "group": run.group, "press_attempts": run.attempts})
            self.out.discard(journal, stem)
            self.out.log("trial", index=index, edge=edge, attempts=run.attempts)
        else:
            self.out.attempt(index, k, res.ft, res.pose, run.attempts[-1])
            self.out.discard(journal)
            if res.outcome == Outcome.ABORTED:
                run.status, run.reason = EdgeStatus.FAILED, res.detail
                self.rec.fault = f"trial {index:02d} ({edge} edge), attempt {k}: {res.detail}"
                self.out.log("fault", index=index, detail=res.detail)
            elif res.outcome == Outcome.INTERRUPTED:
                run.status, run.reason = EdgeStatus.INTERRUPTED, res.detail
                self.out.log("interrupted", index=index, attempt=k, detail=res.detail)
                raise res.fault
        return res

    def push_over(self, run: EdgeRun, rest: Perception, belief: Belief) -> None:
        """The far edge by a push high on the near face (planner.push_over), at the highest face
        point the arm reaches along the arc."""
        s, r = self.s, self.rig.tool.fingertip_radius
        point, axis, _ = edge_geometry(rest, "far", self.width)
        d = -rest.x_O  # into the object, away from the robot
        why = "no near-face point in reach for a push over the far edge"
        top = rest.top_height
        for frac in (0.9, 0.8, 0.7, 0.6, 0.5):
            h = min(frac * top, top - r - 0.01)
            face = near_face_point(rest, h)
            if face is None:
                continue
            plan = plan_push_over(belief, h, s.planner.pull_max_N, s.planner.p_try_min)
            if not plan.feasible:
                why = plan.reason
                continue
            contact = face - (r + 0.001) * d
            try:
                arc = plan_longest_arc(point, axis, contact, self.rig.tool.flange_T_tip, self.rig.park_q,
                                       [push_orientation(d, deg) for deg in (45.0, 30.0, 60.0, 15.0)], s.arc,
                                       min_theta_rad=math.radians(s.far_min_tilt_deg), approach_dir=d)
            except ArcError as e:
                why = f"a push {1e3 * h:.0f} mm high is out of reach: {e}"
                continue
            self.progress("mode2", f"trial {run.trial_index:02d} far edge, attempt {len(run.results) + 1}: a push on the "
                          f"near face {1e3 * h:.0f} mm high, P(tip) {plan.p_tip:.2f}, onset ~{plan.force_N:.1f} N, "
                          f"arc to {math.degrees(arc.thetas[-1]):.0f} deg")
            res = self.attempt(run, rest, arc, point, axis, None,
                               {"mode": "push_over", "h": h, "a": None, "p_tip": plan.p_tip, "meets_target": None})
            if res.outcome != Outcome.TIPPED and run.status != EdgeStatus.FAILED:
                run.status, run.reason = EdgeStatus.NOT_TIPPED, f"the push over the far edge {res.outcome}: {res.detail}"
            return
        run.reason += f"; {why}"

    def edge(self, run: EdgeRun, rest: Perception) -> None:
        s, index, edge = self.s, run.trial_index, run.edge
        point, axis, cands = edge_geometry(rest, edge, self.width)
        kind, limits = (PaperRuleSchedule, {}) if s.policy == "paper" else (RetrySchedule, {"max_attempts": s.max_attempts})
        schedule = kind(self.planner, self.belief(rest, edge), [(h, a) for h, a, _ in cands],
                        force_sd_N=s.attempt_force_sd_N, **limits)
        while True:
            self.rec.stopped_in = f"trial {index:02d} ({edge} edge), planning attempt {len(run.results) + 1}"
            plan = schedule.next()
            if isinstance(plan, Stop):
                run.limit_violations = schedule.violations
                run.status = EdgeStatus.TIPPED if plan.reason == Outcome.TIPPED else EdgeStatus.NOT_TIPPED
                run.reason = plan.reason + ("" if not plan.reasons else ": " + "; ".join(plan.reasons))
                break
            h, a, press_point = cands[plan.candidate]
            try:
                arc = self._arc(point, axis, press_point, rest)
            except ArcError as e:
                self.progress("mode2", f"trial {index:02d} {edge}: press point {1e3 * a:.0f} mm from the edge is out of reach")
                del cands[plan.candidate]
                schedule.candidates = [(c[0], c[1]) for c in cands]
                if not cands:
                    run.status, run.reason = EdgeStatus.UNREACHABLE, f"no press point within reach: {e}"
                    break
                continue
            k = len(run.results) + 1
            chance = "the paper's rule" if math.isnan(plan.p_tip) else f"P(tip) {plan.p_tip:.2f}"
            self.progress("mode2", f"trial {index:02d} {edge} edge, attempt {k}: press {plan.press_N:.1f} N at "
                          f"{1e3 * a:.0f} mm from the edge (h {1e3 * h:.0f} mm), {chance}, "
                          f"arc to {math.degrees(arc.thetas[-1]):.0f} deg")
            res = self.attempt(run, rest, arc, point, axis, plan.press_N,
                               {"mode": "press", "h": h, "a": a, "policy": s.policy,
                                "p_tip": None if math.isnan(plan.p_tip) else plan.p_tip, "meets_target": plan.meets_target})
            if res.outcome == Outcome.TIPPED or run.status == EdgeStatus.FAILED:
                break
            schedule.record(plan, res.outcome, res.peak_pull_N, seed=s.seed)
            self.park()
            try:
                rest = self.perceive(f"after attempt {k} of trial {index:02d}")
            except PerceptionError as e:
                run.status, run.reason = EdgeStatus.FAILED, f"perception after the attempt: {e}"
                self.rec.fault = run.reason
                break
            point, axis, cands = edge_geometry(rest, edge, self.width)
            schedule.candidates = [(h, a) for h, a, _ in cands]
        if edge == "far" and run.status in (EdgeStatus.NOT_TIPPED, EdgeStatus.UNREACHABLE) and not self.rec.fault:
            self.push_over(run, rest, schedule.belief)
        self.out.log("edge", index=index, edge=edge, status=run.status, reason=run.reason)
        if run.status != EdgeStatus.TIPPED:
            self.progress("mode2", f"trial {index:02d} {edge}: {run.status}: {run.reason}")
