"""Press-and-pull trajectories (docs/design.md, "Press-and-pull feasibility"): the fingertip's ball centre on a circle about the
pivot axis at 5 mm/s, the finger turning with the object (or its orientation fixed in the world),
the eta stop rule, the return along the same arc and the retract; every waypoint checked against
the IRB120's inverse kinematics, joint limits and rated joint speeds before the first move."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.errors import FgtipError
from core.models import irb120 as K
from core.models.so3 import rot_about_unit_axis

DOWN = np.array([0.0, 0.0, -1.0])


class ArcError(FgtipError):
    """A planned motion the arm cannot follow: which waypoint, and why."""


@dataclass(frozen=True)
class ArcSettings:
    speed_m_s: float = 0.005  # along the arc
    check_step_deg: float = 1.0  # IK-checked waypoints this far apart (the servo interpolates)
    theta_max_deg: float = 30.0  # the planned arc's end: the eta rule stops it sooner (short of theta*)
    approach_m: float = 0.03  # the press starts this far above the contact
    retract_m: float = 0.03  # and the finger leaves this far up after the return
    speed_margin: float = 0.5  # joint speeds within this share of the rated ones
    # joint 5 kept this far from 0, the wrist singularity (joints 4 and 6 aligned): near it the
    # servo's step needs joint 4 faster than rated, between waypoints the rate check passes
    wrist_margin_deg: float = 10.0
    # every waypoint this far inside the joint limits: the servo's press and yield move the target
    # by millimetres, and a step past a limit sends the IK to the other wrist branch (a 180 deg
    # turn of joint 4 in one period: a random box's far edge planned at joint 4's -160 deg)
    limit_margin_deg: float = 3.0
    # every waypoint's wrist centre this far inside the arm's full reach: a far arc planned out to
    # the stretched arm (0.2 um short of it at x 0.59 m) passed its 1 deg checks, and the servo's
    # step there asked joint 3 for 13 deg in one period (the elbow singularity)
    reach_margin_m: float = 0.005
    # Turn the finger with the object (the paper's alternative to a world-fixed finger): a rigid
    # ball then stays put on the top face instead of skidding ~r theta across it, which biased z_c
    # by a few percent in the sim (docs/design.md, "The sim cell"); the wrist's turn after the tare is the tool
    # gravity that meta.json "tool" lets the estimator take out.
    turn_with_object: bool = True


@dataclass(frozen=True)
class ArcPlan:
    pivot_point: np.ndarray  # shape=(3,) {B} [m]
    axis: np.ndarray  # shape=(3,) y_O: positive turns tip the object over the edge
    thetas: np.ndarray  # shape=(K,) [rad], from 0
    poses: np.ndarray  # shape=(K, 4, 4) base_T_tool (the ball centre) at thetas
    q: np.ndarray  # shape=(K, 6) the joint angles there
    times_s: np.ndarray  # shape=(K,) from the arc's start at speed_m_s
    radius_m: float  # ball centre to the axis
    approach: np.ndarray  # shape=(4, 4) above the contact
    retract: np.ndarray  # shape=(4, 4) above the contact, after the return
    q_approach: np.ndarray  # shape=(6,) the joint angles at approach
    turn_with_object: bool = True
    approach_dir: np.ndarray = field(default_factory=lambda: DOWN.copy())  # how the finger comes onto the contact

    @property
    def speed_m_s(self) -> float:
        """The planned speed along the arc [m/s]."""
        return self.radius_m * float(self.thetas[-1]) / float(self.times_s[-1])

    def pose_at(self, theta: float, start: np.ndarray | None = None) -> np.ndarray:
        """base_T_tool on the arc at theta [rad] (between the checked waypoints too); from start
        (shape=(4, 4)) instead of the planned contact: where the finger touched, millimetres off."""
        return _on_arc(self.pivot_point, self.axis, self.poses[0] if start is None else start, theta,
                       self.turn_with_object)

    def return_path(self, theta_reached: float) -> np.ndarray:
        """The checked waypoints from theta_reached back to 0, the same arc reversed. shape=(J, 4, 4)."""
        back = self.thetas[self.thetas < theta_reached][::-1]
        return np.array([self.pose_at(theta_reached)] + [self.pose_at(t) for t in back])


def _on_arc(pivot: np.ndarray, axis: np.ndarray, start: np.ndarray, theta: float, turn: bool) -> np.ndarray:
    """The start pose turned by theta about the axis through pivot: its position, and its
    orientation when turn (else kept)."""
    T = start.copy()
    R = rot_about_unit_axis(axis, theta)
    T[:3, 3] = pivot + R @ (start[:3, 3] - pivot)
    if turn:
        T[:3, :3] = R @ start[:3, :3]
    return T


def press_orientations(x_O: np.ndarray, tilts_deg=(0.0, 30.0, 45.0, 60.0)) -> list[np.ndarray]:
    """Finger orientations for the press, base_R_tool with the tool's x (the finger) pointing down,
    then tilted by tilts_deg in the tipping plane so that the wrist stays on the robot's side
    (x_O points at the robot): what brings a tall object's top within reach."""
    x_O = np.asarray(x_O, float)
    x_O = np.array([x_O[0], x_O[1], 0.0]) / math.hypot(x_O[0], x_O[1])
    y_O = np.cross([0.0, 0.0, 1.0], x_O)
    out = []
    for tilt in tilts_deg:
        t = math.radians(tilt)
        finger = np.array([0.0, 0.0, -1.0]) * math.cos(t) - x_O * math.sin(t)  # leaning away from the robot
        z_tool = np.cross(finger, y_O)
        out.append(np.column_stack([finger, y_O, z_tool]))
    return out


def plan_arc(pivot_point: np.ndarray, axis: np.ndarray, contact: np.ndarray, flange_T_tip: np.ndarray,
             q_seed: np.ndarray, orientations: list[np.ndarray], s: ArcSettings = ArcSettings(),
             theta_max_rad: float | None = None, approach_dir: np.ndarray = DOWN) -> ArcPlan:
    """The arc for a ball centre at contact [m] ({B}) about the pivot axis, with the first of the
    orientations (base_R_tool) whose every waypoint - approach, arc, retract - the arm reaches
    within its limits at safe joint speeds. ArcError naming the waypoint when none does.
    approach_dir: the way the finger comes onto the contact (down onto a top face, or
    horizontally onto a side face); approach and retract stand off against it."""
    pivot_point, axis, contact = (np.asarray(v, float) for v in (pivot_point, axis, contact))
    approach_dir = np.asarray(approach_dir, float) / np.linalg.norm(approach_dir)
    axis = axis / np.linalg.norm(axis)
    rel = contact - pivot_point
    radius = float(np.linalg.norm(rel - (rel @ axis) * axis))
    if radius < 1e-3:
        raise ArcError("the contact lies on the pivot axis: no arc")
    theta_max = math.radians(s.theta_max_deg) if theta_max_rad is None else theta_max_rad
    step = math.radians(s.check_step_deg)
    thetas = np.r_[np.arange(0.0, theta_max, step), theta_max]
    dt = radius * np.diff(thetas) / s.speed_m_s
    failures = []
    for R, seed in ((R, seed) for R in orientations for seed in (q_seed, wrist_flipped(q_seed))):
        start = np.eye(4)
        start[:3, :3], start[:3, 3] = R, contact
        up = np.eye(4)
        up[:3, :3], up[:3, 3] = R, contact - s.approach_m * approach_dir
        retract = up.copy()
        retract[:3, 3] = contact - s.retract_m * approach_dir
        try:
            q_up = K.inverse(up, flange_T_tip, seed)
            _check_limits(q_up, None, s)
            _check_limits(K.inverse(retract, flange_T_tip, q_up), None, s)
            poses = np.array([_on_arc(pivot_point, axis, start, t, s.turn_with_object) for t in thetas])
            qs = [K.inverse(poses[0], flange_T_tip, q_up)]
            _check_wrist(qs[0], 0.0, s)
            _check_limits(qs[0], 0.0, s)
            _check_reach(qs[0], 0.0, s)
            for i, T in enumerate(poses[1:], start=1):
                q = K.inverse(T, flange_T_tip, qs[-1])
                _check_wrist(q, thetas[i], s)
                _check_limits(q, thetas[i], s)
                _check_reach(q, thetas[i], s)
                rate = np.abs(q - qs[-1]) / dt[i - 1]
                if np.any(rate > s.speed_margin * K.MAX_SPEED):
                    j = int(np.argmax(rate / K.MAX_SPEED))
                    raise ArcError(f"joint {j + 1} would turn at {math.degrees(rate[j]):.0f} deg/s at "
                                   f"{math.degrees(thetas[i]):.0f} deg of the arc (a wrist flip)")
                qs.append(q)
        except (K.IKError, ArcError) as e:
            branch = "" if seed is q_seed else ", the other wrist branch"
            failures.append(f"finger tilted {_tilt_deg(R):.0f} deg{branch}: {e}")
            continue
        return ArcPlan(pivot_point, axis, thetas, poses, np.array(qs), np.r_[0.0, np.cumsum(dt)], radius, up, retract,
                       q_up, s.turn_with_object, approach_dir)
    raise ArcError("no finger orientation reaches the whole arc: " + "; ".join(failures))


def _check_wrist(q: np.ndarray, theta: float, s: ArcSettings) -> None:
    if abs(math.degrees(q[4])) < s.wrist_margin_deg:
        raise ArcError(f"joint 5 at {math.degrees(q[4]):.1f} deg at {math.degrees(theta):.0f} deg of the arc: "
                       f"within {s.wrist_margin_deg:.0f} deg of the wrist singularity")


def wrist_flipped(q: np.ndarray) -> np.ndarray:
    """The same flange pose on the IRB120's other wrist branch (axes 4 and 6 about x, 5 about y,
    meeting in a point: Rx(a + pi) Ry(-b) Rx(c + pi) = Rx(a) Ry(b) Rx(c)), joints 4 and 6 each
    turned by half a turn towards zero (which keeps them inside their limits)."""
    q = np.asarray(q, float).copy()
    for j in (3, 5):
        q[j] += -math.pi if q[j] > 0 else math.pi
    q[4] = -q[4]
    return q


def _check_reach(q: np.ndarray, theta: float, s: ArcSettings) -> None:
    d = float(np.linalg.norm(K.joint_frames(q)[4][:3, 3] - K.SHOULDER))
    if d > K.WRIST_REACH - s.reach_margin_m:
        raise ArcError(f"the arm is stretched to within {1e3 * (K.WRIST_REACH - d):.1f} mm of its full reach at "
                       f"{math.degrees(theta):.0f} deg of the arc (the elbow singularity; the margin is "
                       f"{1e3 * s.reach_margin_m:.0f} mm)")


def _check_limits(q: np.ndarray, theta: float | None, s: ArcSettings) -> None:
    m = math.radians(s.limit_margin_deg)
    for j in range(6):
        if not K.LOWER[j] + m <= q[j] <= K.UPPER[j] - m:
            where = "at the approach" if theta is None else f"at {math.degrees(theta):.0f} deg of the arc"
            raise ArcError(f"joint {j + 1} at {math.degrees(q[j]):.1f} deg {where}: within "
                           f"{s.limit_margin_deg:.0f} deg of its limit ({math.degrees(K.LOWER[j]):.0f}.."
                           f"{math.degrees(K.UPPER[j]):.0f})")


def _tilt_deg(R: np.ndarray) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, -R[2, 0]))))


class EtaStop:
    """The arc's stop rule: once the signal has peaked, stop when it falls to eta of its peak (the
    object is past most of its resistance, short of theta*). The signal is the balancing moment
    about the pivot, m g (x_c cos theta - z_c sin theta), which tracks the distance to theta*
    (the session's; docs/design.md: the pull alone falls early when the press's own moment arm
    changes sign), or the pull force along x_O. min_peak: in the signal's unit."""

    def __init__(self, eta: float = 0.1, min_peak: float = 0.2):
        self.eta, self.min_peak = eta, min_peak
        self.peak = 0.0

    def update(self, value: float) -> bool:
        """True when the arc should stop."""
        self.peak = max(self.peak, value)
        return self.peak >= self.min_peak and value <= self.eta * self.peak


def plan_longest_arc(pivot_point: np.ndarray, axis: np.ndarray, contact: np.ndarray, flange_T_tip: np.ndarray,
                     q_seed: np.ndarray, orientations: list[np.ndarray], s: ArcSettings = ArcSettings(),
                     min_theta_rad: float = math.radians(4.0), step_rad: float = math.radians(2.0),
                     approach_dir: np.ndarray = DOWN) -> ArcPlan:
    """plan_arc to s.theta_max_deg, or else the longest arc the arm reaches, down to
    min_theta_rad: an arc about a far edge runs away from the robot and can leave its reach
    before the eta stop (the moment at lift-off, m g x_c', is what that arc is for). ArcError
    (the full arc's reasons) when not even min_theta_rad is reachable."""
    theta = math.radians(s.theta_max_deg)
    first = None
    while theta >= min_theta_rad - 1e-9:
        try:
            return plan_arc(pivot_point, axis, contact, flange_T_tip, q_seed, orientations, s, theta_max_rad=theta,
                            approach_dir=approach_dir)
        except ArcError as e:
            first = first or e
        theta -= step_rad
    raise ArcError(f"not even {math.degrees(min_theta_rad):.0f} deg of arc is in reach: {first}")
