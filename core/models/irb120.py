"""ABB IRB120 kinematics (docs/design.md, "The sim cell"): forward kinematics, the geometric
Jacobian and inverse kinematics that refuse unreachable targets and joint-limit violations.

Pure numpy; the sim URDF, the hardware driver and the planner's waypoint checks all use this one
model. At q = 0 the arm stands upright with the wrist pointing along +x_B."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.errors import FgtipError
from core.models.so3 import rotvec_from_matrix


@dataclass(frozen=True)
class Joint:
    name: str
    origin: tuple[float, float, float]  # in the parent joint's frame at q = 0 [m]
    axis: tuple[float, float, float]
    lower: float  # [rad]
    upper: float
    max_speed: float  # [rad/s], ABB's product specification


D = math.radians
JOINTS = (
    Joint("joint_1", (0.0, 0.0, 0.0), (0, 0, 1), D(-165), D(165), D(250)),
    Joint("joint_2", (0.0, 0.0, 0.290), (0, 1, 0), D(-110), D(110), D(250)),
    Joint("joint_3", (0.0, 0.0, 0.270), (0, 1, 0), D(-110), D(70), D(250)),
    Joint("joint_4", (0.0, 0.0, 0.070), (1, 0, 0), D(-160), D(160), D(320)),
    Joint("joint_5", (0.302, 0.0, 0.0), (0, 1, 0), D(-120), D(120), D(320)),
    Joint("joint_6", (0.072, 0.0, 0.0), (1, 0, 0), D(-400), D(400), D(420)),
)
LINK_MASSES = (6.2, 3.1, 3.9, 2.9, 1.3, 0.55, 0.14)  # base, links 1-6 [kg]
LOWER = np.array([j.lower for j in JOINTS])
UPPER = np.array([j.upper for j in JOINTS])
MAX_SPEED = np.array([j.max_speed for j in JOINTS])
SHOULDER = np.array([0.0, 0.0, 0.290])
WRIST_REACH = math.hypot(0.070, 0.302) + 0.270  # shoulder to wrist centre, fully stretched


class IKError(FgtipError):
    """Base of the inverse-kinematics refusals (the drivers map them to their typed errors)."""


class OutOfReach(IKError):
    pass


class OutOfLimits(IKError):
    pass


class TooFast(IKError):
    """A servo target that would need a joint faster than its rated speed (near a singularity,
    or a branch switch): refused rather than whipping the wrist while in contact."""




def _elementary(axis: int, angle: float) -> np.ndarray:
    """Rotation about the base axis x (0), y (1) or z (2), shape=(3, 3); the servo's IK calls
    this ~10^5 times a trial, so no general axis-angle here."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == 1:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_AXIS_INDEX = tuple(int(np.argmax(j.axis)) for j in JOINTS)
assert all(sorted(j.axis) == [0, 0, 1] for j in JOINTS)  # joint axes are base axes at q = 0
JOINTS_ORIGIN_TUPLES = tuple(tuple(float(v) for v in j.origin) for j in JOINTS)  # plain floats: the servo path
_ORIGINS = tuple(np.array(o) for o in JOINTS_ORIGIN_TUPLES)


def joint_frames(q: np.ndarray) -> list[np.ndarray]:
    """base_T_joint_i (4x4) after joint i's rotation, i = 1..6."""
    R, p = np.eye(3), np.zeros(3)
    out = []
    for origin, axis, qi in zip(_ORIGINS, _AXIS_INDEX, q):
        p = p + R @ origin
        R = R @ _elementary(axis, qi)
        T = np.zeros((4, 4))
        T[:3, :3], T[:3, 3], T[3, 3] = R, p, 1.0
        out.append(T)
    return out


# The arm's volume as capsules (segment between two joint origins, radius [m]): the sim URDF's
# shapes plus ~2 cm, enough to cut the arm out of a camera cloud. (base->j2, j2->j3, j3->j4,
# j4->j5, j5->flange)
LINK_RADII = (0.11, 0.085, 0.085, 0.065, 0.055)


def body_capsules(q: np.ndarray, flange_T_tip: np.ndarray, sensor_length: float = 0.04,
                  sensor_radius: float = 0.05, finger_radius: float = 0.018) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, end, radius) in {B} of capsules around the arm and its tool at joint angles q: the
    links, then the F/T sensor (sensor_length along the tool from the flange) and the finger on
    to the tip centre. The tip's own ball is the finger capsule's end."""
    frames = joint_frames(q)
    pts = [np.zeros(3), frames[1][:3, 3], frames[2][:3, 3], frames[3][:3, 3], frames[4][:3, 3], frames[5][:3, 3]]
    out = [(a, b, r) for a, b, r in zip(pts, pts[1:], LINK_RADII)]
    flange = frames[5]
    tip = (flange @ flange_T_tip)[:3, 3]
    axis = (tip - flange[:3, 3]) / np.linalg.norm(tip - flange[:3, 3])
    sensor_end = flange[:3, 3] + sensor_length * axis
    return out + [(flange[:3, 3], sensor_end, sensor_radius), (sensor_end, tip, finger_radius)]


def flange_pose(q: np.ndarray) -> np.ndarray:
    """base_T_flange (4x4): the joint-6 frame."""
    return joint_frames(q)[-1]


def tool_pose(q: np.ndarray, flange_T_tip: np.ndarray) -> np.ndarray:
    return flange_pose(q) @ flange_T_tip


def tool_pose_floats(q: np.ndarray, flange_T_tip: np.ndarray) -> np.ndarray:
    """tool_pose in _chain's plain floats: 4x faster, equal to 1e-16 but not to the last bit. For
    the EGM arm's 250 Hz loop; the sim keeps tool_pose, so that its seeded sessions repeat to the
    last bit (docs/decisions/sim-speed.md: a 1e-16 change moves a session's estimates)."""
    return _chain(q)[0] @ flange_T_tip


def jacobian(q: np.ndarray, flange_T_tip: np.ndarray) -> np.ndarray:
    """Geometric Jacobian of the tool point: rows (v, omega) in {B}, shape=(6, 6)."""
    return _jacobian_from_frames(joint_frames(q), flange_T_tip)


def _jacobian_from_frames(frames: list[np.ndarray], flange_T_tip: np.ndarray) -> np.ndarray:
    p_tool = (frames[-1] @ flange_T_tip)[:3, 3]
    J = np.zeros((6, 6))
    for i, (axis, T) in enumerate(zip(_AXIS_INDEX, frames)):
        z = T[:3, axis]  # the joint axis in {B}: that column of the joint's rotation
        r = p_tool - T[:3, 3]
        J[:3, i] = (z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2], z[0] * r[1] - z[1] * r[0])
        J[3:, i] = z
    return J


def pose_error(T: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(position error [m], rotation error as a rotation vector [rad]), shape=(6,)."""
    dR = rotvec_from_matrix(target[:3, :3] @ T[:3, :3].T)
    return np.concatenate((target[:3, 3] - T[:3, 3], dR))


def inverse(target: np.ndarray, flange_T_tip: np.ndarray, seed: np.ndarray,
            tol_m: float = 1e-6, tol_rad: float = 1e-5) -> np.ndarray:
    """Joint angles reaching base_T_tool = target, nearest the seed's branch, inside the limits.

    Raises OutOfReach when no joint angles reach the target at all, OutOfLimits when solutions
    exist only outside the joint limits."""
    wrist = (target @ np.linalg.inv(flange_T_tip) @ _translation(-JOINTS[5].origin[0], 0, 0))[:3, 3]
    d = np.linalg.norm(wrist - SHOULDER)
    if d > WRIST_REACH + 1e-9:
        raise OutOfReach(f"target {np.round(target[:3, 3], 4).tolist()} m: wrist centre {d:.3f} m from the "
                         f"shoulder, beyond the arm's {WRIST_REACH:.3f} m")

    def residual(q):
        return pose_error(tool_pose(q, flange_T_tip), target) * np.r_[1, 1, 1, 0.1, 0.1, 0.1]

    def solve(q0, bounds):
        from scipy.optimize import least_squares  # lazy (0.4 s): Newton above answers nearly every call
        sol = least_squares(residual, q0, bounds=bounds, jac=lambda q: -jacobian(q, flange_T_tip) *
                            np.r_[1, 1, 1, 0.1, 0.1, 0.1][:, None], xtol=1e-12, ftol=1e-12, gtol=1e-12)
        e = pose_error(tool_pose(sol.x, flange_T_tip), target)
        return sol.x, np.linalg.norm(e[:3]) <= tol_m and np.linalg.norm(e[3:]) <= tol_rad
    seed = np.clip(np.asarray(seed, float), LOWER + 1e-9, UPPER - 1e-9)
    q = _newton(target, flange_T_tip, seed, tol_m, tol_rad)
    if q is not None:
        return q
    seeds = (seed, *_seeds(seed, target[:3, 3]))
    for q0 in seeds:
        q, ok = solve(q0, (LOWER, UPPER))
        if ok:
            return q
    for q0 in seeds:
        q, ok = solve(q0, (-np.inf, np.inf))
        if ok:
            bad = [f"{JOINTS[i].name} {math.degrees(q[i]):.1f} deg (limits {math.degrees(LOWER[i]):.0f}.."
                   f"{math.degrees(UPPER[i]):.0f})" for i in range(6) if not LOWER[i] <= q[i] <= UPPER[i]]
            raise OutOfLimits(f"target {np.round(target[:3, 3], 4).tolist()} m: reachable only with " + ", ".join(bad))
    raise OutOfReach(f"target {np.round(target[:3, 3], 4).tolist()} m: no joint angles reach this pose "
                     f"(orientation not achievable there)")


def _chain(q) -> tuple[np.ndarray, list, list]:
    """base_T_flange shape=(4, 4), and each joint's axis and origin in {B}, in plain float
    arithmetic: the 250 Hz servo loops (sim and EGM) ask for this several times a period, and
    numpy's per-call overhead on 3x3 blocks made joint_frames ~4x slower. Same model as
    joint_frames (tested against it)."""
    cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]  # columns of base_R_joint
    px = py = pz = 0.0
    axes, origins = [], []
    for (ox, oy, oz), k, qi in zip(JOINTS_ORIGIN_TUPLES, _AXIS_INDEX, q):
        c0, c1, c2 = cols
        px += c0[0] * ox + c1[0] * oy + c2[0] * oz
        py += c0[1] * ox + c1[1] * oy + c2[1] * oz
        pz += c0[2] * ox + c1[2] * oy + c2[2] * oz
        c, s = math.cos(qi), math.sin(qi)
        i, j = ((1, 2), (2, 0), (0, 1))[k]  # R @ R_k(q) mixes the other two columns
        a, b = cols[i], cols[j]
        cols[i] = [c * a[0] + s * b[0], c * a[1] + s * b[1], c * a[2] + s * b[2]]
        cols[j] = [c * b[0] - s * a[0], c * b[1] - s * a[1], c * b[2] - s * a[2]]
        axes.append(cols[k])
        origins.append((px, py, pz))
    base_T_flange = np.array([[cols[0][0], cols[1][0], cols[2][0], px], [cols[0][1], cols[1][1], cols[2][1], py],
                              [cols[0][2], cols[1][2], cols[2][2], pz], [0.0, 0.0, 0.0, 1.0]])
    return base_T_flange, axes, origins


def tool_pose_and_jacobian(q: np.ndarray, flange_T_tip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(base_T_tool shape=(4, 4), the geometric Jacobian shape=(6, 6)), from _chain's plain floats;
    the same as tool_pose / jacobian (tested against joint_frames and jacobian)."""
    base_T_flange, axes, origins = _chain(q)
    T = base_T_flange @ flange_T_tip
    tx, ty, tz = T[0, 3], T[1, 3], T[2, 3]
    J = []
    for (zx, zy, zz), (ox, oy, oz) in zip(axes, origins):
        rx, ry, rz = tx - ox, ty - oy, tz - oz
        J.append((zy * rz - zz * ry, zz * rx - zx * rz, zx * ry - zy * rx, zx, zy, zz))
    return T, np.array(J).T


_LIMITS = tuple(zip(LOWER.tolist(), UPPER.tolist(), MAX_SPEED.tolist()))


def servo_step(target: np.ndarray, flange_T_tip: np.ndarray, q: np.ndarray, period_s: float = 0.004,
               max_step_m: float = 2e-3, max_step_rad: float = 0.02) -> np.ndarray:
    """Joint angles for a servo target one control period from the arm at q: one Gauss-Newton
    step when the target is near (the residual is then second order, < 1e-5 m for a 4 ms step),
    the full inverse otherwise. Refuses joint-limit violations like inverse(), and any joint
    motion faster than the joint's rated speed over the period (TooFast)."""
    T, J = tool_pose_and_jacobian(q, flange_T_tip)
    e = pose_error(T, target)
    q_new = None
    if math.hypot(e[0], e[1], e[2]) <= max_step_m and math.hypot(e[3], e[4], e[5]) <= max_step_rad:
        try:
            q_new = q + np.linalg.solve(J, e)
        except np.linalg.LinAlgError:  # exactly singular: the damped general solver below
            pass
    if q_new is None or not all(lo <= x <= hi for x, (lo, hi, _) in zip(q_new.tolist(), _LIMITS)):
        q_new = inverse(target, flange_T_tip, q)  # says which joint, or finds another branch
    speeds = [abs(a - b) / period_s for a, b in zip(q_new.tolist(), q.tolist())]
    if any(v > v_max for v, (_, _, v_max) in zip(speeds, _LIMITS)):
        i = max(range(6), key=lambda j: speeds[j] / _LIMITS[j][2])
        raise TooFast(f"target {np.round(target[:3, 3], 4).tolist()} m: {JOINTS[i].name} would turn "
                      f"{math.degrees(q_new[i] - q[i]):.1f} deg in one {1e3 * period_s:.0f} ms period "
                      f"({math.degrees(abs(q_new[i] - q[i]) / period_s):.0f} deg/s, rated "
                      f"{math.degrees(MAX_SPEED[i]):.0f}): a singularity or a change of arm configuration")
    return q_new


def _newton(target, flange_T_tip, seed, tol_m, tol_rad, iterations: int = 8):
    """A few damped Gauss-Newton steps from a nearby seed (the servo's case: the previous
    solution, one 4 ms step away). None unless it converges inside the joint limits."""
    q = seed.copy()
    for _ in range(iterations):
        frames = joint_frames(q)
        e = pose_error(frames[-1] @ flange_T_tip, target)
        if np.linalg.norm(e[:3]) <= tol_m and np.linalg.norm(e[3:]) <= tol_rad:
            return q if np.all(q >= LOWER) and np.all(q <= UPPER) else None
        J = _jacobian_from_frames(frames, flange_T_tip)
        q = q + np.linalg.solve(J.T @ J + 1e-9 * np.eye(6), J.T @ e)
    return None


def _translation(x, y, z) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _seeds(seed: np.ndarray, p: np.ndarray):
    """Other branches to try: wrist flipped around the seed, and a neutral elbow-up, wrist-down
    posture facing the target."""
    for d4, d6 in ((math.pi, -math.pi), (-math.pi, math.pi)):
        s = seed.copy()
        s[3] += d4
        s[4] = -s[4]
        s[5] += d6
        yield np.clip(s, LOWER + 1e-9, UPPER - 1e-9)
    yield np.clip(np.array([math.atan2(p[1], p[0]), 0.3, 0.3, 0.0, 0.9, 0.0]), LOWER + 1e-9, UPPER - 1e-9)
