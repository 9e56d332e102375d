"""ABB IRB120 kinematics (DESIGN.md "Simulation fidelity"): forward kinematics, the geometric
Jacobian and inverse kinematics that refuse unreachable targets and joint-limit violations.

Pure numpy; the sim URDF, the hardware driver and the planner's waypoint checks all use this one
model. At q = 0 the arm stands upright with the wrist pointing along +x_B."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from fgtip.errors import FgtipError


@dataclass(frozen=True)
class Joint:
    name: str
    origin: tuple[float, float, float]  # in the parent joint's frame at q = 0 [m]
    axis: tuple[float, float, float]
    lower: float  # [rad]
    upper: float


D = math.radians
JOINTS = (
    Joint("joint_1", (0.0, 0.0, 0.0), (0, 0, 1), D(-165), D(165)),
    Joint("joint_2", (0.0, 0.0, 0.290), (0, 1, 0), D(-110), D(110)),
    Joint("joint_3", (0.0, 0.0, 0.270), (0, 1, 0), D(-110), D(70)),
    Joint("joint_4", (0.0, 0.0, 0.070), (1, 0, 0), D(-160), D(160)),
    Joint("joint_5", (0.302, 0.0, 0.0), (0, 1, 0), D(-120), D(120)),
    Joint("joint_6", (0.072, 0.0, 0.0), (1, 0, 0), D(-400), D(400)),
)
LINK_MASSES = (6.2, 3.1, 3.9, 2.9, 1.3, 0.55, 0.14)  # base, links 1-6 [kg]
LOWER = np.array([j.lower for j in JOINTS])
UPPER = np.array([j.upper for j in JOINTS])
SHOULDER = np.array([0.0, 0.0, 0.290])
WRIST_REACH = math.hypot(0.070, 0.302) + 0.270  # shoulder to wrist centre, fully stretched


class IKError(FgtipError):
    """Base of the inverse-kinematics refusals (the drivers map them to their typed errors)."""


class OutOfReach(IKError):
    pass


class OutOfLimits(IKError):
    pass


def _rot(axis, angle: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis, float) * angle).as_matrix()


def joint_frames(q: np.ndarray) -> list[np.ndarray]:
    """base_T_joint_i (4x4) after joint i's rotation, i = 1..6."""
    T = np.eye(4)
    out = []
    for j, qi in zip(JOINTS, q):
        step = np.eye(4)
        step[:3, 3] = j.origin
        step[:3, :3] = _rot(j.axis, qi)
        T = T @ step
        out.append(T)
    return out


def flange_pose(q: np.ndarray) -> np.ndarray:
    """base_T_flange (4x4): the joint-6 frame."""
    return joint_frames(q)[-1]


def tool_pose(q: np.ndarray, flange_T_tool: np.ndarray) -> np.ndarray:
    return flange_pose(q) @ flange_T_tool


def jacobian(q: np.ndarray, flange_T_tool: np.ndarray) -> np.ndarray:
    """Geometric Jacobian of the tool point: rows (v, omega) in {B}, shape=(6, 6)."""
    frames = joint_frames(q)
    p_tool = (frames[-1] @ flange_T_tool)[:3, 3]
    J = np.zeros((6, 6))
    for i, (j, T) in enumerate(zip(JOINTS, frames)):
        z = T[:3, :3] @ np.asarray(j.axis, float)
        J[:3, i] = np.cross(z, p_tool - T[:3, 3])
        J[3:, i] = z
    return J


def pose_error(T: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(position error [m], rotation error as a rotation vector [rad]), shape=(6,)."""
    dR = Rotation.from_matrix(target[:3, :3] @ T[:3, :3].T).as_rotvec()
    return np.r_[target[:3, 3] - T[:3, 3], dR]


def inverse(target: np.ndarray, flange_T_tool: np.ndarray, seed: np.ndarray,
            tol_m: float = 1e-6, tol_rad: float = 1e-5) -> np.ndarray:
    """Joint angles reaching base_T_tool = target, nearest the seed's branch, inside the limits.

    Raises OutOfReach when no joint angles reach the target at all, OutOfLimits when solutions
    exist only outside the joint limits."""
    wrist = (target @ np.linalg.inv(flange_T_tool) @ _translation(-JOINTS[5].origin[0], 0, 0))[:3, 3]
    d = np.linalg.norm(wrist - SHOULDER)
    if d > WRIST_REACH + 1e-9:
        raise OutOfReach(f"target {np.round(target[:3, 3], 4).tolist()} m: wrist centre {d:.3f} m from the "
                         f"shoulder, beyond the arm's {WRIST_REACH:.3f} m")

    def residual(q):
        return pose_error(tool_pose(q, flange_T_tool), target) * np.r_[1, 1, 1, 0.1, 0.1, 0.1]

    def solve(q0, bounds):
        sol = least_squares(residual, q0, bounds=bounds, jac=lambda q: -jacobian(q, flange_T_tool) *
                            np.r_[1, 1, 1, 0.1, 0.1, 0.1][:, None], xtol=1e-12, ftol=1e-12, gtol=1e-12)
        e = pose_error(tool_pose(sol.x, flange_T_tool), target)
        return sol.x, np.linalg.norm(e[:3]) <= tol_m and np.linalg.norm(e[3:]) <= tol_rad
    seed = np.clip(np.asarray(seed, float), LOWER + 1e-9, UPPER - 1e-9)
    q = _newton(target, flange_T_tool, seed, tol_m, tol_rad)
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


def _newton(target, flange_T_tool, seed, tol_m, tol_rad, iterations: int = 8):
    """A few damped Gauss-Newton steps from a nearby seed (the servo's case: the previous
    solution, one 4 ms step away). None unless it converges inside the joint limits."""
    q = seed.copy()
    for _ in range(iterations):
        e = pose_error(tool_pose(q, flange_T_tool), target)
        if np.linalg.norm(e[:3]) <= tol_m and np.linalg.norm(e[3:]) <= tol_rad:
            return q if np.all(q >= LOWER) and np.all(q <= UPPER) else None
        J = jacobian(q, flange_T_tool)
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
