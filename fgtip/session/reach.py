"""Whether the arm can serve an object where it stands, asked before anything moves at it: the
push of Mode 1 and a press-and-pull arc over the near edge planned from the first perception,
as the session will plan them. When it cannot, the same plans for the same object moved over
the table (the perceived geometry translated, its yaw kept) say where it could: the message
names the span along x at its y and along y at its x.

The plans are kinematic (inverse kinematics within the joint limits, the approach clear of the
object): a pose they pass may still fail in the physics (a slide, a slip), one they refuse cannot
work. The far edge is not asked: a session without it falls back to one pivot."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from core.errors import FgtipError
from fgtip.perception.result import Perception, PressCandidate
from planner.arc import ArcError, ArcSettings, plan_arc, press_orientations
from planner.push_plan import PushPlan, PushSettings, plan_push


@dataclass(frozen=True)
class ReachSettings:
    """Where the region is looked for, {B} [m] (the object's middle; inside the cameras' view,
    x 0.20-0.85 and y +-0.35 m, by a 5 cm half-width); the step of its search."""

    x_span_m: tuple[float, float] = (0.25, 0.76)
    y_span_m: tuple[float, float] = (-0.30, 0.30)
    step_m: float = 0.03  # each position a push and an arc planned: ~0.1-0.3 s, most of it the refusals


@dataclass(frozen=True)
class Plans:
    """The session's planning inputs (SessionSettings' and the rig's)."""

    flange_T_tip: np.ndarray  # shape=(4, 4)
    park_q: np.ndarray  # shape=(6,) the arm's joints where every move starts
    tip_radius_m: float
    m_range: tuple[float, float]  # [kg] the mass prior
    push: PushSettings = PushSettings()
    arc: ArcSettings = ArcSettings()
    min_tilt_deg: float = 4.0  # an arc shorter than this does not count
    max_candidates: int = 10


def translated(rest: Perception, dx: float, dy: float) -> Perception:
    """The perceived object moved by (dx, dy) [m] over the table, its yaw kept."""
    d = np.array([dx, dy, 0.0])
    return replace(rest, pivot_point=rest.pivot_point + d, push_point=rest.push_point + d,
                   press_candidates=tuple(PressCandidate(c.point + d, c.h, c.a) for c in rest.press_candidates),
                   com_xy_mean=rest.com_xy_mean + d[:2], footprint_hull=rest.footprint_hull + d[:rest.footprint_hull.shape[1]],
                   object_points=rest.object_points + d if len(rest.object_points) else rest.object_points)


def push_lever(rest: Perception) -> tuple[float, float]:
    """(mean, sd) [m] of the far edge's distance from the CoM, W - x_c, as the push plan takes it
    (twice vision's x_c prior where the width is not seen)."""
    W = rest.width if rest.width is not None else 2 * rest.x_c_prior[0]
    return W - rest.x_c_prior[0], rest.x_c_prior[1]


def _through(hull: np.ndarray, origin: np.ndarray, d: np.ndarray) -> float:
    """How far from origin (inside the convex hull, shape=(N, 2)) along d the hull's boundary
    lies [m]; the hull's extent along d from origin where origin is outside it."""
    best = -math.inf
    for p, q in zip(hull, np.roll(hull, -1, axis=0)):
        e = q - p
        den = d[0] * -e[1] + d[1] * e[0]  # origin + t d = p + s e, solved by Cramer's rule
        if abs(den) < 1e-12:
            continue
        w = p - origin
        t, u = (w[0] * -e[1] + w[1] * e[0]) / den, (d[0] * w[1] - d[1] * w[0]) / den
        if t > 0 and -1e-9 <= u <= 1 + 1e-9:
            best = max(best, t)
    return best if math.isfinite(best) else float(((hull - origin) @ d).max())


def push_faces(rest: Perception) -> dict[str, tuple[np.ndarray, np.ndarray, tuple[float, float]]]:
    """The faces Mode 1 may push, by name: (push point {B} [m], direction into the object, the
    tip-away lever's (mean, sd) [m]). "near": perception's, on the face towards the robot, along
    -x_O (every session's before the side faces). "left" and "right": the side faces as the robot
    sees them looking at the object (left: towards +y_B for an object in front of it), pushed
    along -+y_O, low on the face where the line through vision's CoM along the push meets the
    footprint; the lever from that CoM to the opposite side, its sd vision's CoM SD along the
    push. Mode 1 measures mu_t m g whichever way the object slides: near the robot, where a push
    from its side puts the wrist over the base, a side push keeps the wrist beside the object. (The
    far face, pushed towards the robot, is not offered: the wrist reaching over the object meets
    it or the arm's reach.)"""
    d_near = np.array([rest.push_direction[0], rest.push_direction[1], 0.0])
    d_near /= np.linalg.norm(d_near)
    faces = {"near": (np.asarray(rest.push_point, float), d_near, push_lever(rest))}
    hull, com = np.asarray(rest.footprint_hull, float)[:, :2], np.asarray(rest.com_xy_mean, float)
    cov = np.diag(np.asarray(rest.com_xy_sd, float) ** 2)
    to_left = np.cross([0.0, 0.0, 1.0], d_near)  # the robot's left, looking along the near push
    for name, d in (("left", -to_left), ("right", to_left)):
        point = np.r_[com - d[:2] * _through(hull, com, -d[:2]), rest.push_point[2]]
        faces[name] = (point, d, (_through(hull, com, d[:2]), float(math.sqrt(d[:2] @ cov @ d[:2]))))
    return faces


def plan_mode1_push(rest: Perception, p: Plans, seed: int = 0) -> tuple[str, PushPlan]:
    """(face, plan): the first face of p.push.faces, in its order, whose push plans
    (planner.push_plan: its finger angles, the wrist and sensor clear of the object); ArcError
    naming each face's reason when none does."""
    faces, errors = push_faces(rest), []
    for name in p.push.faces:
        point, d, lever = faces[name]
        try:
            return name, plan_push(point, d, p.tip_radius_m, p.m_range, lever, p.flange_T_tip, p.park_q, p.push, seed=seed,
                                   obstacle=(rest.footprint_hull, rest.top_height))
        except ArcError as e:
            errors.append(f"{name} face: {e}")
    raise ArcError("; ".join(errors))


def problems(rest: Perception, p: Plans) -> list[str]:
    """What the arm cannot do for the object as perceived: [] when the push and a near arc plan."""
    out = []
    try:
        plan_mode1_push(rest, p)
    except FgtipError as e:  # ArcError among them
        out.append(f"Mode 1's push: {e}")
    first = None
    for c in rest.press_candidates[: p.max_candidates]:
        try:  # the shortest arc the session takes: a longer one starts with its waypoints
            plan_arc(rest.pivot_point, rest.pivot_axis, c.point + [0.0, 0.0, p.tip_radius_m], p.flange_T_tip,
                     p.park_q, press_orientations(rest.x_O), p.arc, theta_max_rad=math.radians(p.min_tilt_deg))
            break
        except ArcError as e:
            first = first or str(e)
    else:
        out.append("the press over the near edge: " + (first or "no press candidates"))
    return out


def _span(ok: list[tuple[float, bool]], at: float) -> tuple[float, float] | None:
    """The run of passing positions nearest `at` (contiguous on the grid)."""
    runs, cur = [], []
    for v, good in ok:
        if good:
            cur.append(v)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    if not runs:
        return None
    best = min(runs, key=lambda r: min(abs(v - at) for v in r))
    return best[0], best[-1]


def region(rest: Perception, p: Plans, s: ReachSettings = ReachSettings()) -> str:
    """Where the same object could stand, in words: the span along x (at its y) and along y (at
    its x) of the pivot point over which the plans pass."""
    x0, y0 = float(rest.pivot_point[0]), float(rest.pivot_point[1])
    c = rest.com_xy_mean  # the object's middle, not its edge, is what a user places
    cx, cy = float(c[0]) - x0, float(c[1]) - y0
    xs = np.arange(s.x_span_m[0], s.x_span_m[1] + 1e-9, s.step_m)
    ys = np.arange(s.y_span_m[0], s.y_span_m[1] + 1e-9, s.step_m)
    along_x = [(float(x), not problems(translated(rest, x - cx - x0, 0.0), p)) for x in xs]
    along_y = [(float(y), not problems(translated(rest, 0.0, y - cy - y0), p)) for y in ys]
    sx, sy = _span(along_x, x0 + cx), _span(along_y, y0 + cy)
    def m(v):
        return f"{round(v, 2) + 0.0:.2f}"  # no "-0.00"
    if sx is None and sy is None:
        return (f"no position within x {m(s.x_span_m[0])}..{m(s.x_span_m[1])} m at y {m(y0 + cy)} m, nor along y at "
                f"x {m(x0 + cx)} m, serves it as it stands (turn it, or a lower or smaller object)")
    parts = []
    if sx is not None:
        parts.append(f"x {m(sx[0])}..{m(sx[1])} m at y {m(y0 + cy)} m")
    if sy is not None:
        parts.append(f"y {m(sy[0])}..{m(sy[1])} m at x {m(x0 + cx)} m")
    return "its middle within " + " or ".join(parts) + " (searched within the cameras' view)"
