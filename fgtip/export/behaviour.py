"""Does a written asset behave as the object was measured? Each simulator loads the file itself and
the object is, standing on a table:

- tipped: a horizontal force at the top (above the CoM, along x_P) servoes its tilt about the
  near edge slowly up past the estimated theta*; the tilt at which the force needed crosses zero
  is where the CoM passes over the edge (quasi-static: at a constant rate the applied moment is
  the gravity moment's negative). The table here holds the edge (its friction wins the contact):
  at mu_t a horizontal force alone slides most objects before they tip, which is why fgtip presses.
- pushed low (SLIDE_HEIGHT_FRAC of the top height, along -x_P at the CoM's y): the smallest
  constant push that slides it SLIDE_MOVED_M within SLIDE_HOLD_S, found by bisection, against
  mu_t m g. The table's friction is 1, so the contact's is the object's mu_t by each format's rule.

Both compare with the values the manifest says were written (the estimate), not with any truth.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81
DT = 1e-3  # [s] both simulators' step
TIP_RATE = math.radians(2.0)  # [rad/s] the tilt servo's ramp
TIP_PAST = math.radians(4.0)  # how far past the estimated theta* the ramp goes
SLIDE_HEIGHT_FRAC = 0.05
SLIDE_HOLD_S = 1.0
SLIDE_MOVED_M = 2e-3
SLIDE_BISECTIONS = 9  # from [0.8, 1.2] mu_t m g: 0.08 % of it
TIP_TOL_DEG = 0.5  # issue 15's bars
SLIDE_TOL = 0.03


@dataclass(frozen=True)
class Behaviour:
    simulator: str  # "pybullet" | "mujoco"
    tip_deg: float  # the tilt where the force needed at the top crosses zero [deg]
    theta_star_deg: float  # the estimate's atan2(x_c, z_c) [deg]
    slide_N: float  # the smallest constant low push that slides it [N]
    mu_m_g_N: float  # mu_t m g of the written values [N]

    @property
    def tip_error_deg(self) -> float:
        return self.tip_deg - self.theta_star_deg

    @property
    def slide_error(self) -> float:
        return self.slide_N / self.mu_m_g_N - 1

    @property
    def ok(self) -> bool:
        return abs(self.tip_error_deg) <= TIP_TOL_DEG and abs(self.slide_error) <= SLIDE_TOL

    def line(self) -> str:
        return (f"{self.simulator:<9} tips at {self.tip_deg:6.2f} deg (theta* {self.theta_star_deg:.2f}, "
                f"{self.tip_error_deg:+.2f} deg; bar 0.5), slides at {self.slide_N:.4f} N (mu_t m g {self.mu_m_g_N:.4f}, "
                f"{100 * self.slide_error:+.2f} %; bar 3 %): {'ok' if self.ok else 'FAILS'}")


class TableWorld:
    """One simulator world with the object on a table: the few calls the checks and the replay need."""

    def step(self) -> None: ...
    def pose(self) -> tuple[np.ndarray, np.ndarray]: ...  # world_R_P, world_p_P
    def force(self, world_f: np.ndarray, world_point: np.ndarray, torque=None) -> None: ...  # for the next step


class BulletTable(TableWorld):
    def __init__(self, urdf: str, table_friction: float):
        import pybullet as pb
        self.pb, self.cid = pb, pb.connect(pb.DIRECT)
        kw = {"physicsClientId": self.cid}
        pb.setGravity(0, 0, -GRAVITY, **kw)
        pb.setTimeStep(DT, **kw)
        plane = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, **kw), **kw)
        pb.changeDynamics(plane, -1, lateralFriction=table_friction, **kw)
        self.body = pb.loadURDF(urdf, basePosition=[0, 0, 0], flags=pb.URDF_USE_INERTIA_FROM_FILE, **kw)
        from scipy.spatial.transform import Rotation
        info = pb.getDynamicsInfo(self.body, -1, **kw)  # the inertial frame in the link's: the CoM, the principal axes
        self.P_R_inertial = Rotation.from_quat(info[4]).as_matrix()
        self.P_p_inertial = np.asarray(info[3], float)
        self._f = None

    def step(self) -> None:
        if self._f is not None:
            self.pb.applyExternalForce(self.body, -1, self._f[0].tolist(), self._f[1].tolist(), self.pb.WORLD_FRAME,
                                       physicsClientId=self.cid)
            if self._f[2] is not None:
                self.pb.applyExternalTorque(self.body, -1, list(map(float, self._f[2])), self.pb.WORLD_FRAME,
                                            physicsClientId=self.cid)
        self.pb.stepSimulation(physicsClientId=self.cid)
        self._f = None

    def pose(self):
        from scipy.spatial.transform import Rotation
        p, q = self.pb.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)  # the inertial frame's
        R = Rotation.from_quat(q).as_matrix() @ self.P_R_inertial.T
        return R, np.asarray(p) - R @ self.P_p_inertial

    def force(self, f, point, torque=None) -> None:
        self._f = (np.asarray(f, float), np.asarray(point, float), torque)

    def close(self) -> None:
        self.pb.disconnect(self.cid)

    def unstable(self) -> bool:
        return False


class MujocoTable(TableWorld):
    def __init__(self, xml: str, table_friction: float, table_priority: int):
        import mujoco
        self.mj = mujoco
        spec = mujoco.MjSpec.from_file(xml)
        spec.option.timestep = DT
        spec.option.gravity = [0, 0, -GRAVITY]
        table = spec.worldbody.add_geom()
        # a plane: MuJoCo's box-mesh contact gave an edge standing on a box the mesh face's normal,
        # tilted with the body, and the tilted normal forces slid it (docs/export.md)
        table.type, table.size = mujoco.mjtGeom.mjGEOM_PLANE, [2, 2, 0.1]
        table.friction, table.priority = [table_friction, 0.005, 0.0001], table_priority
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        self.body = self.m.nbody - 1
        mujoco.mj_forward(self.m, self.d)

    def step(self) -> None:
        self.mj.mj_step(self.m, self.d)
        self.d.xfrc_applied[self.body] = 0

    def pose(self):
        return self.d.xmat[self.body].reshape(3, 3).copy(), self.d.xpos[self.body].copy()

    def unstable(self) -> bool:
        """MuJoCo reset the state after a NaN or huge acceleration (it also logs MUJOCO_LOG.TXT)."""
        return self.d.warning[self.mj.mjtWarning.mjWARN_BADQACC].number > 0

    def force(self, f, point, torque=None) -> None:
        com = self.d.xipos[self.body]
        self.d.xfrc_applied[self.body, :3] = f
        self.d.xfrc_applied[self.body, 3:] = np.cross(np.asarray(point) - com, f) + (0 if torque is None else torque)

    def close(self) -> None:
        pass


def settle(sim: TableWorld, s: float = 0.3) -> None:
    for _ in range(int(s / DT)):
        sim.step()


def tip_angle(sim: TableWorld, values: dict, com: np.ndarray, top_height: float) -> float:
    """The tilt [rad] about the near edge at which the horizontal force at the top crosses zero."""
    m, x_c, z_c = values["m"], values["x_c"], values["z_c"]
    r = math.hypot(x_c, z_c)
    k_theta = 20 * m * GRAVITY * r  # [N m/rad]: 20 x the gravity's negative stiffness at theta*
    inertia = m * (r * r + (top_height ** 2 + x_c ** 2) / 12)  # about the edge, roughly: for the damping
    kp, kd = k_theta / top_height, 2 * math.sqrt(k_theta * inertia) / top_height  # per lever at the top
    top = np.array([com[0], com[1], top_height])
    settle(sim)
    end = math.atan2(x_c, z_c) + TIP_PAST
    thetas, forces = [], []
    prev = None
    for i in range(int(end / TIP_RATE / DT) + 1):
        R, p = sim.pose()
        theta = math.atan2(R[0, 2], R[2, 2])
        omega = 0.0 if prev is None else (theta - prev) / DT
        prev = theta
        f = kp * (TIP_RATE * i * DT - theta) - kd * (omega - TIP_RATE)
        sim.force(f * R[:, 0] * np.array([1, 1, 0]) / max(np.linalg.norm(R[:2, 0]), 1e-9), p + R @ top)
        thetas.append(theta)
        forces.append(f)
        sim.step()
    th, fo = np.array(thetas), np.array(forces)
    lifted = th > math.radians(1.0)
    cross = np.flatnonzero(lifted[:-1] & (fo[:-1] > 0) & (fo[1:] <= 0))
    if not len(cross):
        return math.nan
    k = cross[0]
    near = lifted & (np.abs(th - th[k]) < math.radians(1.0))  # a line through the crossing's neighbourhood
    a, b = np.polyfit(th[near], fo[near], 1)
    return float(-b / a)


def slide_force(make, values: dict, com: np.ndarray, top_height: float) -> float:
    """The smallest constant push [N] low on the near face along -x_P that slides the object
    SLIDE_MOVED_M in SLIDE_HOLD_S (bisection from 0.8 to 1.2 mu_t m g)."""
    mg_mu = values["mu_t"] * values["m"] * GRAVITY
    lo, hi = 0.8 * mg_mu, 1.2 * mg_mu
    z = SLIDE_HEIGHT_FRAC * top_height
    for _ in range(SLIDE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        sim = make()
        try:
            settle(sim)
            R0, p0 = sim.pose()
            for _ in range(int(SLIDE_HOLD_S / DT)):
                R, p = sim.pose()
                sim.force(-mid * R0[:, 0], p + R @ np.array([com[0], com[1], z]))
                sim.step()
            moved = np.linalg.norm((sim.pose()[1] - p0)[:2])
        finally:
            sim.close()
        lo, hi = (lo, mid) if moved > SLIDE_MOVED_M else (mid, hi)
    return 0.5 * (lo + hi)


def check_body(simulator: str, path: str, values: dict, com, top_height: float) -> Behaviour:
    """Tip and push the asset at path (a URDF for pybullet, an MJCF for mujoco)."""
    com = np.asarray(com, float)
    grip = 2.0  # the tipping table's friction: holds the edge
    if simulator == "pybullet":
        def make(friction=1.0):
            return BulletTable(path, friction)
        tipper = make(grip / values["mu_t"])  # pybullet multiplies: grip on the contact
    else:
        def make(friction=1.0, priority=0):
            return MujocoTable(path, friction, priority)
        tipper = make(grip, 2)  # the table's higher priority: its friction on the contact
    try:
        tip = tip_angle(tipper, values, com, top_height)
    finally:
        tipper.close()
    slide = slide_force(make, values, com, top_height)
    return Behaviour(simulator, math.degrees(tip), math.degrees(math.atan2(values["x_c"], values["z_c"])), slide,
                     values["mu_t"] * values["m"] * GRAVITY)


def check_files(out: str, manifest: dict) -> dict:
    """The mean asset's URDF in pybullet and MJCF in MuJoCo, those written: {"ok", "lines", "results"}."""
    mean = manifest["mean"]
    results = []
    for fmt, sim in (("urdf", "pybullet"), ("mjcf", "mujoco")):
        if fmt in mean["files"]:
            results.append(check_body(sim, os.path.join(out, mean["files"][fmt]), mean, mean["com"],
                                      manifest["top_height"]))
    return {"ok": all(r.ok for r in results), "lines": [r.line() for r in results], "results": results}
