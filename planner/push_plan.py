"""The Mode 1 push plan: low on a face (the session's choice: the near one, into the object along
-x_O, or a side one) at 5 mm/s, the finger 45 deg down (or 60, 75 deg where 45 is out of reach);
it stops at a force above which the object would rather tip away (about its far edge) than
slide - then the session reports mu_t as a lower bound."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.models import irb120 as K
from planner.arc import ArcError, wrist_flipped
from planner.clearance import capsules_hit_prism, joint_path_hits
from planner.press_model import G


@dataclass(frozen=True)
class PushSettings:
    speed_m_s: float = 0.005
    travel_m: float = 0.015  # the slip onset comes within millimetres; more would move the object far
    standoff_m: float = 0.03  # the approach starts this far back
    push_max_N: float = 45.0  # arm and SI-65-5 (65 N in x, y) limit on the push
    epsilon: float = 0.05  # the stop force is this lower quantile of the tip-away force
    finger_down_deg: float = 45.0
    # steeper fingers, tried in turn when the first is out of reach: near the robot a 45 deg finger
    # puts the wrist over the base (joint 3 past its limit at x 0.34-0.38 m); at 60-75 deg the
    # wrist stands over the contact instead. The contact is the same ball on the same face.
    finger_down_alternatives_deg: tuple[float, ...] = (60.0, 75.0)
    clearance_m: float = 0.15  # the approach comes down onto the start from this far above
    approach_margin_m: float = 0.01  # the joint move to above the start keeps the arm this far off the object
    # every joint this far inside its limits: at joint 4's -160 deg stop the servo's first step
    # along the push left the limits and the inverse took the other wrist branch, 180 deg away
    limit_margin_deg: float = 3.0
    # the arm and the sensor (not the finger) this far off the object at the touch, beyond the capsules' own
    # radii (already generous: a 60 deg push at x 0.38 m, 6 mm clear by them, ran in the sim; a 75 deg one at 0.34 m,
    # the wrist 11 mm into the box, did not touch the face with the ball)
    body_margin_m: float = 0.0
    # the faces Mode 1 may push, tried in this order (fgtip.session.reach.push_faces): the near face
    # (along -x_O, from the robot's side), then the side faces (along -+y_O) where it is out of reach
    faces: tuple[str, ...] = ("near", "left", "right")

    def __post_init__(self):
        if not self.faces or len(set(self.faces)) != len(self.faces) or not set(self.faces) <= {"near", "left", "right"}:
            raise ValueError(f"PushSettings.faces must name some of near, left, right once each, not {self.faces}")


@dataclass(frozen=True)
class PushPlan:
    contact: np.ndarray  # shape=(3,) the ball centre touching the face, {B} [m]
    direction: np.ndarray  # shape=(3,) horizontal, into the object
    base_R_tool: np.ndarray  # shape=(3, 3) the finger along its x, 45 deg down towards the object
    start: np.ndarray  # shape=(4, 4) standoff pose
    end: np.ndarray  # shape=(4, 4) after travel_m
    speed_m_s: float
    stop_force_N: float  # push force at which it stops: tipping away is then likelier than a slide
    q_start: np.ndarray  # shape=(6,)
    q_end: np.ndarray  # shape=(6,)
    above: np.ndarray  # shape=(4, 4) the start raised by clearance_m: where a joint move brings the arm
    q_above: np.ndarray  # shape=(6,)


def push_orientation(direction: np.ndarray, down_deg: float = 45.0) -> np.ndarray:
    """base_R_tool for pushing along a horizontal direction: the finger (tool x) along it, tilted
    down_deg below the horizontal. shape=(3, 3)."""
    d = np.array([direction[0], direction[1], 0.0]) / math.hypot(direction[0], direction[1])
    down = math.radians(down_deg)
    finger = d * math.cos(down) - np.array([0.0, 0.0, math.sin(down)])
    y = np.cross([0.0, 0.0, 1.0], d)
    return np.column_stack([finger, y, np.cross(finger, y)])


def tip_away_force(m, lever_m, push_height_m, g: float = G):
    """Horizontal push [N] at push_height_m that tips the object about its far edge, lever_m
    (W - x_c) behind the CoM."""
    return m * g * lever_m / push_height_m


def plan_push(push_point: np.ndarray, push_direction: np.ndarray, tip_radius_m: float, m_range: tuple[float, float],
              lever_m: tuple[float, float], flange_T_tip: np.ndarray, q_seed: np.ndarray,
              s: PushSettings = PushSettings(), seed: int = 0, table_z: float = 0.0,
              mu_t_range: tuple[float, float] = (0.05, 1.2),
              obstacle: tuple[np.ndarray, float] | None = None) -> PushPlan:
    """push_point, push_direction: perception's (on the face, low; horizontal into the object).
    m_range [kg]: the mass prior (vision's volume x a density range); lever_m: (mean, sd) of the
    far edge's distance from the CoM, W - x_c [m] (its mean is used). A low push tips the object
    away before it slides only where mu_t > (W - x_c) / h (whatever m is); the stop force is the
    epsilon quantile of the tip-away force over the prior's objects that would (log-uniform m,
    mu_t uniform over mu_t_range), or push_max_N when fewer than epsilon would. The finger's
    down-force is left out: it loads the table and adds f_down W to the moment that tipping must
    overcome, so without it the rule stops early, never late. table_z: the table's height in {B}
    under the push point [m]. obstacle: the object as perception sees it, (footprint hull in {B}
    shape=(N, 2 or 3), top height [m]): when the joint move from q_seed to above the start would
    sweep the arm through it, the approach comes from above the object's top instead, and
    ArcError when that does not clear it either."""
    d = np.asarray(push_direction, float)
    d = np.array([d[0], d[1], 0.0]) / math.hypot(d[0], d[1])
    contact = np.asarray(push_point, float) - (tip_radius_m + 0.001) * d
    h = float(push_point[2]) - table_z
    if h <= 0:
        raise ArcError(f"the push point is {1e3 * h:.0f} mm above the table: it must be on the face, above it")
    rng = np.random.default_rng(seed)
    m = np.exp(rng.uniform(math.log(m_range[0]), math.log(m_range[1]), 20000))
    mu_t = rng.uniform(*mu_t_range, m.size)
    # it tips away first only where mu_t m g > m g lever / h: mu_t above lever / h, whatever m
    # is. The lever is vision's mean: the uniform-over-footprint prior's tail (a CoM on the far
    # rim) would stop every push - an object standing on its own keeps its CoM off its rim
    tips_first = mu_t * h > lever_m[0]
    stop = s.push_max_N
    if tips_first.mean() > s.epsilon:
        stop = min(stop, float(np.quantile(tip_away_force(m[tips_first], lever_m[0], h), s.epsilon)))
    first = None
    for deg in (s.finger_down_deg, *s.finger_down_alternatives_deg):
        try:
            return _push_at(contact, d, deg, stop, flange_T_tip, q_seed, s, obstacle)
        except ArcError as e:
            first = first or ArcError(f"{e} (finger {s.finger_down_deg:g} deg down; nor at "
                                      f"{', '.join(f'{a:g}' for a in s.finger_down_alternatives_deg)} deg)"
                                      if s.finger_down_alternatives_deg else str(e))
    raise first


def _push_at(contact: np.ndarray, d: np.ndarray, down_deg: float, stop: float, flange_T_tip: np.ndarray,
             q_seed: np.ndarray, s: PushSettings, obstacle) -> PushPlan:
    R = push_orientation(d, down_deg)
    poses = []
    for p in (contact - s.standoff_m * d, contact + s.travel_m * d):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        poses.append(T)
    above = poses[0].copy()
    above[2, 3] += s.clearance_m
    try:
        q_above, q0, q1 = _push_joints(above, poses, flange_T_tip, q_seed, s.limit_margin_deg)
        if obstacle is not None:
            hull, top = np.asarray(obstacle[0], float)[:, :2], float(obstacle[1])
            at_contact = np.eye(4)
            at_contact[:3, :3], at_contact[:3, 3] = R, contact
            q_touch = K.inverse(at_contact, flange_T_tip, q0)
            # a steep finger brings the wrist and the sensor over the contact: they must clear the
            # face the ball touches (the finger itself does not: its ball is on the face)
            if capsules_hit_prism(K.body_capsules(q_touch, flange_T_tip)[:-1], hull, top, s.body_margin_m):
                raise ArcError(f"with the finger {down_deg:g} deg down the wrist or the F/T sensor would hit the object "
                               "as the ball touches it")
            if joint_path_hits(np.asarray(q_seed, float), q_above, flange_T_tip, hull, top, s.approach_margin_m):
                # a yawed object's corner in the way of the swing down: come from over its top, on
                # the push's own arm configuration (seeded from its start: no wrist flip on the way down)
                above[2, 3] = max(above[2, 3], top + s.clearance_m)
                q_above = K.inverse(above, flange_T_tip, q0)
                if joint_path_hits(np.asarray(q_seed, float), q_above, flange_T_tip, hull, top, s.approach_margin_m):
                    raise ArcError("no joint move to the push's start clears the object, not even over its top")
    except K.IKError as e:
        raise ArcError(f"the push cannot be reached: {e}") from None
    return PushPlan(contact, d, R, poses[0], poses[1], s.speed_m_s, stop, q0, q1, above, q_above)


def _push_joints(above: np.ndarray, poses: list, flange_T_tip: np.ndarray, q_seed: np.ndarray,
                 margin_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joints above the start, at the start and at the end, the push's two on one wrist branch (the
    one the inverse finds from q_seed, else the other), every joint margin_deg inside its limits."""
    m = math.radians(margin_deg)
    q_first = K.inverse(above, flange_T_tip, q_seed)
    worst = None
    for branch in (q_first, wrist_flipped(q_first)):
        if not ((branch >= K.LOWER).all() and (branch <= K.UPPER).all()):
            continue
        q_above = K.inverse(above, flange_T_tip, branch)
        q0 = K.inverse(poses[0], flange_T_tip, q_above)
        q1 = K.inverse(poses[1], flange_T_tip, q0)
        qs = np.array([q_above, q0, q1])
        if np.abs(q1 - q0)[3:].max() > math.pi / 4:
            continue  # the inverse changed branch along the push: the servo would turn the wrist over
        inside = np.minimum(qs - (K.LOWER + m), (K.UPPER - m) - qs)
        if inside.min() >= 0:
            return q_above, q0, q1
        k, j = np.unravel_index(int(np.argmin(inside)), inside.shape)
        if worst is None or inside[k, j] > worst[0]:
            worst = (inside[k, j], j, qs[k, j])
    if worst is None:
        raise ArcError("the push's start and end lie on different wrist branches: the servo would turn the "
                       "wrist over between them")
    _, j, q = worst
    raise ArcError(f"the push needs joint {j + 1} at {math.degrees(q):.1f} deg on either wrist branch: within "
                   f"{margin_deg:.0f} deg of its limit ({math.degrees(K.LOWER[j]):.0f}..{math.degrees(K.UPPER[j]):.0f})")
