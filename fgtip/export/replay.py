"""The exported asset taken again through each trial's recorded press-and-pull, in pybullet (the
URDF) and in MuJoCo (the MJCF): the replayed moment-tilt curve beside the recorded one.

What is replayed, over the lifted samples in their recorded time: the recorded force on the
object (the F/T's, in the trial's pivot frame {O}) at the recorded contact (the fingertip centre
at rest less its radius, fixed in the object), plus a stiff PD on the tilt that keeps the asset
on the recorded tilt; across the arc a PD holds the contact where it was and a torque about the
vertical holds the heading, as the finger's pressed pad did. Neither has a moment about the pivot
axis. The finger is in that sense kinematic - the object goes where the recorded fingertip took
it - without replaying the fingertip's positions, which a force-controlled arc into a 10 kN/m pad
makes a matter of 0.1 mm (docs/decisions/sim-ready-export.md). The replayed moment is the moment
of the whole applied force about the pivot: where the asset is the recorded object it equals the
recorded one.

Each curve is reduced as the estimator reduces a trial: tau = A cos(theta) - B sin(theta) fitted
by least squares (its theta* = atan2(A, B)), and the median moment per TILT_BIN_DEG of tilt.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from fgtip.export.behaviour import DT, BulletTable, MujocoTable, settle

TILT_BIN_DEG = 0.5
SERVO_STIFFNESS = 20.0  # x the gravity's negative stiffness m g |CoM - edge| [N m/rad], as the tip check's
TOLERANCE_REL = 0.02  # a replay's binned moment within 2 % of m g x_arm of the other's (docs/export.md)


@dataclass(frozen=True)
class Curve:
    theta: np.ndarray  # shape=(n,) [rad] about the trial's pivot axis
    tau: np.ndarray  # shape=(n,) applied moment about the pivot [N m]
    unstable: bool = False  # the simulator diverged on the way (MuJoCo's bad-acceleration warning)

    def amplitudes(self) -> tuple[float, float]:
        """(A, B) of tau = A cos - B sin by least squares [N m]."""
        X = np.column_stack([np.cos(self.theta), -np.sin(self.theta)])
        (A, B), *_ = np.linalg.lstsq(X, self.tau, rcond=None)
        return float(A), float(B)

    def theta_star(self) -> float:
        A, B = self.amplitudes()
        return math.atan2(A, B)

    def binned(self, edges: np.ndarray) -> np.ndarray:
        """Median tau per tilt bin (NaN where a bin is empty)."""
        i = np.digitize(self.theta, edges) - 1
        return np.array([np.median(self.tau[i == k]) if np.any(i == k) else np.nan for k in range(len(edges) - 1)])


@dataclass(frozen=True)
class Recorded:
    """One trial's lifted samples as the estimator prepared them, in its true pivot frame {O}."""
    t: np.ndarray  # shape=(n,) [s] since the tare
    theta: np.ndarray  # shape=(n,) [rad]
    tau: np.ndarray  # shape=(n,) the applied moment about the pivot, bias removed [N m]
    force_xz: np.ndarray  # shape=(n, 2) the force on the object along x_O, z_O [N]
    contact_xz: np.ndarray  # shape=(2,) the contact at rest, {O} [m]
    far_edge: bool


def recorded(prepared, nuisance: dict, radius: float) -> Recorded:
    from fgtip.graph.predictive import recorded_moment
    blk = prepared.block
    theta, tau = recorded_moment(blk, nuisance)
    delta = np.asarray(nuisance["delta"]["mean"], float)
    contact = blk.tip_q_rest - delta - np.array([0.0, radius])
    return Recorded(blk.dt_tare, theta, tau, blk.force_xz, contact, blk.far_edge)


def replay(sim, rec: Recorded, manifest: dict) -> Curve:
    """rec replayed on the asset in sim (a behaviour.BulletTable or MujocoTable world, the object at rest)."""
    mean = manifest["mean"]
    e_near, width = manifest["near_edge_x"], manifest["width"]
    sign = -1.0 if rec.far_edge else 1.0  # x_O along x_P (near) or against it (far)
    O_P = np.array([e_near - width if rec.far_edge else e_near, 0.0, 0.0])
    com = np.asarray(mean["com"], float)
    arm = math.hypot(com[0] - O_P[0], com[2])
    k = SERVO_STIFFNESS * mean["m"] * 9.81 * arm
    inertia = mean["m"] * arm * arm + float(np.array(mean["inertia"])[1, 1])
    kd = 2 * math.sqrt(k * inertia)
    settle(sim)
    R0, p0 = sim.pose()
    x_O, z = sign * R0[:, 0], np.array([0.0, 0.0, 1.0])
    y_O = np.cross(z, x_O)
    O_w = p0 + R0 @ O_P
    c_P = O_P + np.array([sign * rec.contact_xz[0], 0.0, rec.contact_xz[1]])  # the contact, fixed in the object
    t = rec.t - rec.t[0]
    times = np.arange(0.0, t[-1], DT)
    th_ref = np.interp(times, t, rec.theta)
    om_ref = np.gradient(th_ref, DT)
    fx_rec, fz_rec = (np.interp(times, t, rec.force_xz[:, j]) for j in range(2))
    ramp = np.clip(times / 0.2, 0, 1)  # the recorded force on over 0.2 s, from rest
    k_y = SERVO_STIFFNESS * mean["m"] * 9.81 / arm  # [N/m]: the tilt servo's stiffness at the arm's length
    d_y = 2 * math.sqrt(k_y * mean["m"])
    c0 = p0 + R0 @ c_P
    I_zz = float(np.array(mean["inertia"])[2, 2]) + mean["m"] * float(c_P[0] - com[0]) ** 2  # about the contact
    k_yaw, d_yaw = k, 2 * math.sqrt(k * I_zz)
    theta, tau = [], []
    prev = prev_point = prev_yaw = None
    for i in range(len(times)):
        R, p = sim.pose()
        zb = R @ R0.T @ z
        th = math.atan2(float(zb @ x_O), float(zb[2]))
        om = 0.0 if prev is None else (th - prev) / DT
        prev = th
        point = p + R @ c_P
        v_y = 0.0 if prev_point is None else float((point - prev_point) @ y_O) / DT
        prev_point = point
        lever = float((point - O_w) @ z)
        fx = ramp[i] * fx_rec[i] + (k * (th_ref[i] - th) + kd * (om_ref[i] - om)) / max(lever, 1e-3)
        fy = k_y * float((c0 - point) @ y_O) - d_y * v_y  # the finger's grip across the arc
        f = fx * x_O + fy * y_O + ramp[i] * fz_rec[i] * z
        Rr = R @ R0.T
        yaw = math.atan2(Rr[1, 0], Rr[0, 0])
        w_z = 0.0 if prev_yaw is None else (yaw - prev_yaw) / DT
        prev_yaw = yaw
        sim.force(f, point, torque=(-k_yaw * yaw - d_yaw * w_z) * z)  # the pad's grip against turning
        sim.step()
        theta.append(th)
        tau.append(float(np.cross(point - O_w, f) @ y_O))
    th, ta = np.array(theta), np.array(tau)
    keep = times > 0.3  # past the ramp and the servo's first error
    return Curve(th[keep], ta[keep], sim.unstable())


def replay_run(run: str, out: str, manifest: dict) -> dict:
    """Every trial of run replayed on the exported mean asset in pybullet and MuJoCo, each prepared
    with the report's estimator settings and recorded with the report's nuisances (the session's,
    not a new estimate's). Returns {trial index: {"edge", "recorded", "pybullet", "mujoco"}}."""
    import dataclasses
    import json

    from core.errors import DataQualityError
    from core.trial.reader import read_trial_set
    from fgtip.preprocess.tip import prepare_trial
    from fgtip.settings import EstimatorSettings
    with open(os.path.join(run, "report.json")) as f:
        rep = json.load(f)
    known = {f.name for f in dataclasses.fields(EstimatorSettings)}
    settings = EstimatorSettings(**{k: v for k, v in (rep.get("settings") or {}).items() if k in known})
    nuisance = {t["index"]: t["nuisance"] for t in rep.get("trials", []) if t.get("nuisance")}
    ts = read_trial_set(run)
    mean = manifest["mean"]
    radius = ts.meta.fingertip_radius or 0.0
    rows = {}
    for tr in ts.trials:
        if tr.index not in nuisance:
            continue
        try:
            prep = prepare_trial(tr, settings)
        except DataQualityError:
            continue
        rec = recorded(prep, nuisance[tr.index], radius)
        curves = {"recorded": Curve(rec.theta, rec.tau)}
        for fmt, key, make in (("urdf", "pybullet", lambda p: BulletTable(p, 1.0)),
                               ("mjcf", "mujoco", lambda p: MujocoTable(p, 1.0, 0))):
            if fmt in mean["files"]:
                sim = make(os.path.join(out, mean["files"][fmt]))
                try:
                    curves[key] = replay(sim, rec, manifest)
                finally:
                    sim.close()
        rows[tr.index] = {"edge": "far" if rec.far_edge else "near", **curves}
    return rows


def compare(rows: dict, manifest: dict) -> dict:
    """Per trial: each curve's theta* (fit) and binned RMS difference from the recorded one and
    between the simulators, relative to m g x_arm (A)."""
    out = {}
    for idx, r in rows.items():
        rec = r["recorded"]
        A = abs(rec.amplitudes()[0])
        edges = np.radians(np.arange(1.0, math.degrees(rec.theta.max()), TILT_BIN_DEG))
        b = {k: r[k].binned(edges) for k in ("recorded", "pybullet", "mujoco") if k in r}

        def rms(a, c, b=b, A=A):
            d = b[a] - b[c]
            return float(np.sqrt(np.nanmean(d * d)) / A) if np.any(np.isfinite(d)) else None
        e = {"edge": r["edge"], "theta_star_deg": {k: math.degrees(r[k].theta_star()) for k in b},
             "max_tilt_deg": {k: math.degrees(float(np.max(r[k].theta))) for k in b},
             "unstable": [k for k in b if r[k].unstable]}
        e["rms_rel"] = {f"{a}-{c}": rms(a, c) for a, c in (("pybullet", "recorded"), ("mujoco", "recorded"),
                                                           ("mujoco", "pybullet")) if a in b and c in b}
        out[idx] = e
    return out
