"""Physically consistent synthetic trials with known truth.

Press-and-pull: the finger presses F_p straight down a distance a from the tipping edge on the
top face and pulls horizontally so the moment balance about the true edge holds at every tilt
(quasistatic), with hysteresis +b while pulling and -b while returning; before lift-off the pull
ramps up with the object at rest (the table still carries it). A base edge rounded with radius
rho (SynthObject.edge_radius) rolls: the body turns about the rounding's centre, which moves rho
theta outwards, and the balance is about the contact below it; x_c and the press distance are
from the side face, which vision sees. The fingertip centre turns
rigidly with the object (no finger slip). Mode 1: a horizontal push at 5 mm/s, force rising with
the contact stiffness until mu_t (m g + f_down), then sliding. The sensor model adds drift from
the tare, white noise, quantisation and saturation; the vision pivot and the x_c prior are off by
draws from their SDs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.models.frames import Z_UP
from core.noise import NoiseModel, sensor_reading
from core.trial.records import (
    SCHEMA,
    STATE_HOLD,
    STATE_PRESS,
    STATE_PULL,
    STATE_PUSH,
    STATE_RETRACT,
    STATE_RETURN,
    FtStream,
    PoseStream,
)
from fgtip.synth.objects import SynthObject

TIP_T_SENSOR = np.array([0.004, -0.003, -0.120])  # sensor origin in the fingertip frame [m]
TIP_Q_SENSOR = Rotation.from_euler("z", 30, degrees=True).as_quat()


@dataclass(frozen=True)
class TrialSpec:
    near_edge_point: tuple = (0.45, 0.0, 0.0)  # point on the near edge in {B} [m]
    yaw: float = 0.0  # object yaw [rad]: the near edge's x_O is (-cos yaw, -sin yaw, 0)
    edge: str = "near"
    press_a: float = 0.012  # press distance from the tipping edge into the footprint [m]
    press_N: float = 6.0
    speed: float = 0.005  # fingertip speed along the arc [m/s]
    eta: float = 0.1  # stop when the balancing moment falls to eta of its value at rest
    fs: float = 500.0  # F/T and pose rate [Hz]
    with_return: bool = True
    fingertip_radius: float = 0.010
    tool_yaw: float = 0.3  # fingertip frame yaw about z_B (z pointing down) [rad]
    gravity: float = 9.81
    push_height: float = 0.02
    contact_stiffness: float = 3000.0  # [N/m] for the Mode 1 force ramp


def edge_frame(obj: SynthObject, spec: TrialSpec, edge: str) -> tuple[np.ndarray, np.ndarray]:
    """(pivot point in {B}, pivot_R_base) of the true near or far edge."""
    x_near = np.array([-math.cos(spec.yaw), -math.sin(spec.yaw), 0.0])
    p = np.asarray(spec.near_edge_point, float)
    x = x_near if edge == "near" else -x_near
    point = p if edge == "near" else p - obj.width * x_near
    y = np.cross(Z_UP, x)
    return point, np.vstack([x, y, Z_UP])


def base_R_tip(spec: TrialSpec) -> np.ndarray:
    return Rotation.from_euler("z", spec.tool_yaw).as_matrix() @ Rotation.from_euler("x", math.pi).as_matrix()


def _rot_xz(theta: np.ndarray, x: float, z: float, rho: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Body point (x, z) at rest, after the object tipped by theta about y_O: turned about the edge
    (sharp: the origin; rounded with radius rho: its centre (-rho, rho), rolled rho theta)."""
    c, s = np.cos(theta), np.sin(theta)
    u, v = x + rho, z - rho
    return -rho + rho * theta + u * c + v * s, rho - u * s + v * c


def sensor_wrench(contact_B: np.ndarray, force_on_object_B: np.ndarray, ball_B: np.ndarray,
                  spec: TrialSpec) -> np.ndarray:
    """Exact load on the tool in {S} about {S} for a point contact. shape=(N, 6)."""
    R_tip = base_R_tip(spec)
    base_R_sensor = R_tip @ Rotation.from_quat(TIP_Q_SENSOR).as_matrix()
    sensor_B = ball_B + R_tip @ TIP_T_SENSOR
    f_tool = -force_on_object_B
    tau_tool = np.cross(contact_B - sensor_B, f_tool)
    # rows times base_R_sensor: sensor_R_base applied to each
    return np.column_stack([f_tool @ base_R_sensor, tau_tool @ base_R_sensor])


def stop_angle(x_arm: float, z_c: float, eta: float) -> float:
    """Tilt where x cos(theta) - z sin(theta) = eta x."""
    rho, phi = math.hypot(x_arm, z_c), math.atan2(z_c, x_arm)
    return math.acos(eta * x_arm / rho) - phi


def simulate_trial(obj: SynthObject, spec: TrialSpec, noise: NoiseModel, rng: np.random.Generator):
    """Returns (FtStream, PoseStream, vision pivot dict, true pivot dict)."""
    g, a, H, r = spec.gravity, spec.press_a, obj.top_height, spec.fingertip_radius
    rho = obj.edge_radius
    x_arm = (obj.x_c if spec.edge == "near" else obj.width - obj.x_c) - rho  # from the contact
    h = obj.z_c - rho  # above the rounding's centre
    b = noise.hysteresis_frac * obj.m * g * x_arm
    Fp = spec.press_N
    R_ball = math.hypot(a - rho, H + r - rho)
    omega = spec.speed / R_ball
    th_max = stop_angle(x_arm, h, spec.eta)
    t_arc = th_max / omega
    lift = (obj.m * g * x_arm + b + (a - rho) * Fp) / H
    land = (obj.m * g * x_arm - b + (a - rho) * Fp) / H
    # (duration, state, kind); kinds: approach, press, hold, prelift, pull, return, land, release, leave
    plan = [(0.5, STATE_PRESS, "approach"), (0.5, STATE_PRESS, "press"), (1.0, STATE_HOLD, "hold"),
            (0.4, STATE_PULL, "prelift"), (t_arc, STATE_PULL, "pull")]
    if spec.with_return:
        plan += [(t_arc, STATE_RETURN, "return"), (0.3, STATE_RETURN, "land")]
    plan += [(0.3, STATE_RETRACT, "release"), (1.2, STATE_RETRACT, "leave")]
    parts = []
    t0 = 0.0
    for dur, state, kind in plan:
        n = max(1, int(round(dur * spec.fs)))
        tau = np.arange(n) / spec.fs  # time within the part
        u = tau / dur
        theta = np.zeros(n)
        Fu = np.zeros(n)
        Fpress = np.full(n, Fp)
        lift_off = np.zeros(n)  # fingertip height above contact when out of contact
        contact = np.ones(n, bool)
        sgn = 1.0
        if kind == "approach":
            Fpress[:] = 0
            contact[:] = False
            lift_off = 0.005 * (1 - u)
        elif kind == "press":
            Fpress = Fp * u
        elif kind == "prelift":
            Fu = lift * u
        elif kind == "pull":
            theta = omega * tau
        elif kind == "return":
            theta = th_max - omega * tau
            sgn = -1.0
        elif kind == "land":
            Fu = land * (1 - u)
        elif kind == "release":
            Fpress = Fp * (1 - u)
        elif kind == "leave":
            Fpress[:] = 0
            contact[:] = False
            lift_off = 0.005 * u
        cx, cz = _rot_xz(theta, -a, H, rho)
        if kind in ("pull", "return"):
            # about the contact, (rho theta - rho, 0): the table's reaction has no moment there
            need = obj.m * g * (x_arm * np.cos(theta) - h * np.sin(theta)) + sgn * b
            Fu = (need - (cx + rho - rho * theta) * Fpress) / cz
        bx, bz = _rot_xz(theta, -a, H + r, rho)
        parts.append(dict(t=t0 + tau, state=np.full(n, state), cx=cx, cz=cz, bx=bx, bz=bz + lift_off,
                          fx=np.where(contact, Fu, 0.0), fz=np.where(contact, -Fpress, 0.0)))
        t0 += n / spec.fs
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    point, pivot_R_base = edge_frame(obj, spec, spec.edge)
    zeros = np.zeros_like(cat["t"])

    def to_B(x, z):
        return point + np.column_stack([x, zeros, z]) @ pivot_R_base

    contact_B, ball_B = to_B(cat["cx"], cat["cz"]), to_B(cat["bx"], cat["bz"])
    f_B = np.column_stack([cat["fx"], zeros, cat["fz"]]) @ pivot_R_base
    w = sensor_wrench(contact_B, f_B, ball_B, spec)
    reading = sensor_reading(w, cat["t"], noise, rng)
    q = Rotation.from_matrix(base_R_tip(spec)).as_quat()
    pose = PoseStream(t=cat["t"].copy(), base_t_tip=ball_B + rng.normal(size=ball_B.shape) * noise.pose_sd,
                      base_q_tip=np.tile(q, (len(cat["t"]), 1)), state=cat["state"].astype(int))
    ft = FtStream(t=cat["t"].copy(), wrench=reading)
    vision = vision_pivot(point, pivot_R_base, noise, rng)
    return ft, pose, vision, {"point": point.tolist(), "axis": pivot_R_base[1].tolist(), "hysteresis_Nm": b,
                              "stop_angle_rad": th_max}


def vision_pivot(point: np.ndarray, pivot_R_base: np.ndarray, noise: NoiseModel, rng) -> dict:
    e = np.array([rng.normal(0, noise.pivot_sd), rng.uniform(-0.02, 0.02), rng.normal(0, noise.pivot_sd)])
    yaw = rng.normal(0, noise.axis_sd)
    axis = Rotation.from_euler("z", yaw).as_matrix() @ pivot_R_base[1]
    return {"point": (point + e @ pivot_R_base).tolist(), "axis": axis.tolist(),
            "sd_m": max(noise.pivot_sd, 1e-4)}


def simulate_push(obj: SynthObject, spec: TrialSpec, noise: NoiseModel, rng: np.random.Generator):
    """Mode 1: push low on the near face, away from the robot.
    Returns (FtStream, PoseStream, truth {"f_t", "f_down"} [N])."""
    g, v, r = spec.gravity, spec.speed, spec.fingertip_radius
    point, pivot_R_base = edge_frame(obj, spec, "near")
    u = -pivot_R_base[0]  # into the object
    kdown = 0.05  # the finger's friction presses down a little: f_down = kdown * f_t
    f_slip = obj.mu_t * obj.m * g / (1 - obj.mu_t * kdown)
    t_ramp = f_slip / (spec.contact_stiffness * v)
    gap = 0.010  # approach from 10 mm: 2 s out of contact at 5 mm/s
    plan = [(gap / v, STATE_PUSH, "approach"), (t_ramp, STATE_PUSH, "ramp"), (5.0, STATE_PUSH, "slide"),
            (0.2, STATE_RETRACT, "release"), (1.5, STATE_RETRACT, "leave")]
    ts, states, F, xs = [], [], [], []
    t0, x0 = 0.0, 0.0
    for dur, state, kind in plan:
        n = max(1, int(round(dur * spec.fs)))
        tau = np.arange(n) / spec.fs
        f = {"approach": np.zeros(n), "ramp": f_slip * tau / dur, "slide": np.full(n, f_slip),
             "release": f_slip * (1 - tau / dur), "leave": np.zeros(n)}[kind]
        moving = kind in ("approach", "ramp", "slide")
        x = x0 + (v * tau if moving else -0.02 * tau)
        ts.append(t0 + tau)
        states.append(np.full(n, state))
        F.append(f)
        xs.append(x)
        t0 += n / spec.fs
        x0 = x[-1] + (v / spec.fs if moving else 0.0)
    t, state, f, x = map(np.concatenate, (ts, states, F, xs))
    start = point - pivot_R_base[0] * 0.0 + Z_UP * spec.push_height + (-u) * (r + gap)
    ball_B = start + x[:, None] * u
    contact_B = ball_B + r * u
    f_B = f[:, None] * u - (kdown * f)[:, None] * Z_UP
    w = sensor_wrench(contact_B, f_B, ball_B, spec)
    reading = sensor_reading(w, t, noise, rng)
    q = Rotation.from_matrix(base_R_tip(spec)).as_quat()
    pose = PoseStream(t=t, base_t_tip=ball_B + rng.normal(size=ball_B.shape) * noise.pose_sd,
                      base_q_tip=np.tile(q, (len(t), 1)), state=state.astype(int))
    return FtStream(t=t.copy(), wrench=reading), pose, {"f_t": f_slip, "f_down": kdown * f_slip}


def base_meta(obj: SynthObject, spec: TrialSpec, vision: dict, rng, x_c_prior_sd: float | None,
              width_sd: float | None, prior_error: bool = True) -> dict:
    """meta.json for a synthetic object; the priors' means are off by draws from their SDs."""
    err = (lambda sd: rng.normal(0, sd)) if prior_error else (lambda sd: 0.0)
    d = {"schema": SCHEMA, "object": obj.name, "gravity": spec.gravity,
         "fingertip_radius": spec.fingertip_radius,
         "tip_T_sensor": {"xyz": TIP_T_SENSOR.tolist(), "qxyzw": TIP_Q_SENSOR.tolist()},
         "pivot": vision}
    if x_c_prior_sd is not None:
        d["x_c"] = {"mean": obj.x_c + err(x_c_prior_sd), "sd": x_c_prior_sd}
    if width_sd is not None:
        d["width"] = {"mean": obj.width + err(width_sd), "sd": width_sd}
    d["ground_truth"] = {"m": obj.m, "z_c": obj.z_c, "x_c": obj.x_c, "mu_t": obj.mu_t, "width": obj.width,
                         "theta_star": math.atan2(obj.x_c, obj.z_c)}
    return d
