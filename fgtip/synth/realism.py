"""A realistic press-and-pull generator: the exact generator's quasistatic physics in the public
release's cell, plus the error sources a real cell has and the estimation model does not carry.

It is a separate mode (python -m fgtip.synth OBJECT --realism ...), not a change to the exact
generator: the exact one checks that the estimator is right on its own model; this one checks
that the posterior stays honest when the model is wrong. Every magnitude is a documented field of
`Realism`, drawn per trial (or per object) from the range given there; the ranges come from what
the public release and the paper show of a real cell (docs/estimation.md gives the sources).

What differs from the exact model, per trial:
- the object stands where it was left: its edge is off the nominal line by placement_sd_m, and
  under the press it creeps along x_O during the pull (pivot_creep_sd_m), and stays there;
- the finger is world-fixed, so the contact point moves along the top face by f r theta relative
  to the object (f ~ U(skid_frac)); the ball centre then does not turn rigidly with the object
  and z_c reads a few percent high (the release's README says as much of its world-fixed finger);
- tip and top face give under the load (compliance_m_per_N, one value per object): ball and
  contact move with the force;
- the press lands at a different point (press_point_sd_m) with a different force each trial;
- fingertip/pivot friction (hysteresis) of a trial-dependent size;
- the dwell at the top is logged as hold (state 2), as the release does: 1, 2, 3, 2, 4, 5;
- the F/T has an offset left in the data (out of contact: 0.4-4.4 % of m g x_c in torque, as the
  release's files read) on top of the exact model's noise and drift; F/T and pose come on two
  clocks (about 470 Hz and 80 Hz) with jitter, the pose's states on the pose clock;
- the given x_c is off by x_c_error_sd_m (how well a person knows a real object's CoM);
- Mode 1: the table's friction varies along the push (friction_wobble_rel), the push has no pose.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from core.noise import NoiseModel, sensor_reading
from core.trial.records import (
    FT_COLUMNS,
    POSE_COLUMNS,
    STATE_HOLD,
    STATE_PRESS,
    STATE_PULL,
    STATE_RETRACT,
    STATE_RETURN,
    FtStream,
    PoseStream,
)
from core.trial.writer import write_csv
from fgtip.importers import press_pull
from fgtip.synth.dataset import SynthDataset
from fgtip.synth.generator import TrialSpec, edge_frame, stop_angle
from fgtip.synth.objects import SynthObject

# The release's cell (fgtip.importers.press_pull): tipping towards the robot, x_O = -x_B.
RELEASE_EDGE = press_pull.PIVOT_POINT
RELEASE_TIP_T_SENSOR = np.array([-press_pull.BALL_TO_WRENCH_ORIGIN_M, 0.0, 0.0])
RELEASE_BASE_R_TIP = Rotation.from_euler("y", 90, degrees=True).as_matrix()  # the tool's +x points down
FINE_HZ = 2000.0  # the physics' time grid; both clocks sample it


@dataclass(frozen=True)
class Realism:
    """Error sources of a real cell; (lo, hi) tuples are uniform draws per trial."""

    ft_rate_hz: float = 470.0  # the release's Net F/T rate
    pose_rate_hz: float = 80.0  # the release's fingertip pose rate
    clock_jitter_frac: float = 0.1  # sample-time jitter, uniform +- this fraction of a period
    dwell_s: float = 0.5  # hold at the reversal (state 2)
    dwell_state: int = STATE_HOLD  # how the dwell is logged (the release: hold)
    placement_sd_m: float = 1.5e-3  # edge position trial to trial (the release corrects creep of mm)
    # The edge slides along x_O over the pull under the press. Whatever its sign it pulls z_c low
    # here (0.5 mm: theta* +0.3 to +0.6 deg on the box); the paper's z_c errors are all high or
    # nil, so creep is at most a fraction of a millimetre.
    pivot_creep_sd_m: float = 2e-4
    skid_frac: tuple = (0.0, 1.0)  # contact moves along the face by f r theta, f ~ U
    fingertip_radius_m: float = press_pull.FINGERTIP_RADIUS_M
    press_point_sd_m: float = 2e-3  # press location trial to trial
    press_force_rel_sd: float = 0.05
    compliance_m_per_N: tuple = press_pull.PAD_COMPLIANCE_M_PER_N  # tip and top face give along the load, per object
    hysteresis_frac: tuple = (0.01, 0.04)  # fingertip/pivot friction, fraction of m g x_arm
    torque_offset_frac: tuple = (0.004, 0.044)  # offset left in the data, fraction of m g x_c
    force_offset_sd_N: float = 0.05
    x_c_error_sd_m: float = 2e-3  # error of the given x_c (one per object)
    friction_wobble_rel: float = 0.02  # slow variation of the table's friction along the push

    @staticmethod
    def off() -> Realism:
        """The exact model's physics in the release's cell and layout (two clocks, the dwell)."""
        return Realism(placement_sd_m=0.0, pivot_creep_sd_m=0.0, skid_frac=(0.0, 0.0), press_point_sd_m=0.0,
                       press_force_rel_sd=0.0, compliance_m_per_N=(0.0, 0.0), hysteresis_frac=(0.02, 0.02),
                       torque_offset_frac=(0.0, 0.0), force_offset_sd_N=0.0, x_c_error_sd_m=0.0,
                       friction_wobble_rel=0.0)


def _clock(t_end: float, rate: float, jitter: float, rng) -> np.ndarray:
    n = int(t_end * rate)
    t = np.arange(n) / rate + rng.uniform(-jitter, jitter, n) / rate
    return np.clip(t, 0.0, t_end)


def _reading(w_fine: np.ndarray, t_fine: np.ndarray, t: np.ndarray, offset: np.ndarray, noise: NoiseModel,
             rng) -> np.ndarray:
    w = np.column_stack([np.interp(t, t_fine, w_fine[:, j]) for j in range(6)]) + offset
    return sensor_reading(w, t, noise, rng)


def _sensor_wrench(contact_B, force_on_object_B, ball_B) -> np.ndarray:
    """Exact load on the tool in {S} about {S} (sensor axes = the ball's, release cell)."""
    sensor_B = ball_B + RELEASE_BASE_R_TIP @ RELEASE_TIP_T_SENSOR
    f_tool = -force_on_object_B
    tau_tool = np.cross(contact_B - sensor_B, f_tool)
    return np.column_stack([f_tool @ RELEASE_BASE_R_TIP, tau_tool @ RELEASE_BASE_R_TIP])


def _offset(obj: SynthObject, real: Realism, g: float, rng) -> np.ndarray:
    tau = rng.uniform(*real.torque_offset_frac, 3) * obj.m * g * obj.x_c * rng.choice([-1, 1], 3)
    return np.r_[rng.normal(0, real.force_offset_sd_N, 3), tau]


def _rot(theta, x, z):
    c, s = np.cos(theta), np.sin(theta)
    return x * c + z * s, -x * s + z * c


def simulate_trial(obj: SynthObject, spec: TrialSpec, noise: NoiseModel, real: Realism, rng,
                   edge: str = "near", comp: float | None = None) -> tuple[FtStream, PoseStream, dict]:
    """One press-and-pull in the release's cell; comp: the object's compliance [m/N] (drawn if
    None). Returns (ft, pose, truth of this trial)."""
    g, H, r = spec.gravity, obj.top_height, real.fingertip_radius_m
    a = max(0.004, spec.press_a + rng.normal(0, real.press_point_sd_m))
    Fp = spec.press_N * max(0.5, 1 + rng.normal(0, real.press_force_rel_sd))
    x_arm = obj.x_c if edge == "near" else obj.width - obj.x_c
    b = rng.uniform(*real.hysteresis_frac) * obj.m * g * x_arm
    skid = rng.uniform(*real.skid_frac)
    creep = rng.normal(0, real.pivot_creep_sd_m)
    comp = rng.uniform(*real.compliance_m_per_N) if comp is None else comp
    placement = rng.normal(0, real.placement_sd_m)
    omega = spec.speed / math.hypot(a, H + r)
    th_max = stop_angle(x_arm, obj.z_c, spec.eta)
    t_arc = th_max / omega
    mg_x = obj.m * g * x_arm
    plan = [(0.5, STATE_PRESS, "approach"), (0.5, STATE_PRESS, "press"), (1.0, STATE_HOLD, "hold"),
            (0.4, STATE_PULL, "prelift"), (t_arc, STATE_PULL, "pull"), (real.dwell_s, real.dwell_state, "dwell"),
            (t_arc, STATE_RETURN, "return"), (0.3, STATE_RETURN, "land"), (0.3, STATE_RETRACT, "release"),
            (1.2, STATE_RETRACT, "leave")]
    cols = {k: [] for k in ("t", "state", "theta", "need", "Fp", "contact", "lift", "creep", "Fu_ramp")}
    t0 = 0.0
    for dur, state, kind in plan:
        n = max(1, int(round(dur * FINE_HZ)))
        u = np.arange(n) / n
        theta = {"pull": th_max * u, "dwell": np.full(n, th_max), "return": th_max * (1 - u)}.get(kind, np.zeros(n))
        sgn = {"return": -np.ones(n), "dwell": 1 - 2 * u}.get(kind, np.ones(n))
        need = obj.m * g * (x_arm * np.cos(theta) - obj.z_c * np.sin(theta)) + sgn * b
        press = {"approach": 0 * u, "press": Fp * u, "release": Fp * (1 - u), "leave": 0 * u}.get(kind, Fp + 0 * u)
        # the pull where the moment balance does not set it: ramps before lift-off and after landing
        lift = (mg_x + (b if kind == "prelift" else -b) + a * Fp) / H
        fixed = {"prelift": lift * u, "land": lift * (1 - u)}.get(kind, np.zeros(n))
        cols["Fu_ramp"].append(np.full(n, np.nan) if kind in ("pull", "dwell", "return") else fixed)
        cols["t"].append(t0 + u * dur)
        cols["state"].append(np.full(n, state))
        cols["theta"].append(theta)
        cols["need"].append(need)
        cols["Fp"].append(press)
        cols["contact"].append(np.full(n, kind not in ("approach", "leave")))
        cols["lift"].append({"approach": 0.005 * (1 - u), "leave": 0.005 * u}.get(kind, 0 * u))
        cols["creep"].append(creep * (u if kind == "pull" else (0 * u if kind in ("approach", "press", "hold", "prelift")
                                                              else np.ones(n))))
        t0 += dur
    c = {k: np.concatenate(v) for k, v in cols.items()}
    th = c["theta"]
    # the contact point stays under the world-fixed ball: relative to the object it moves along the
    # face away from the edge, so the ball turns less than the object (z_c reads high, as the release says)
    s = -skid * r * th
    bx0, bz0 = -a + s, np.full_like(th, H)
    nx, nz = _rot(th, 0.0, 1.0)
    Fu = np.zeros_like(th)
    dx = dz = np.zeros_like(th)
    for _ in range(2):  # the deflection moves the contact, which changes the pull that balances
        cx, cz = _rot(th, bx0, bz0)
        cx, cz = cx + c["creep"] + dx, cz + dz
        px = cx - c["creep"]  # about the (crept) pivot
        Fu = np.where(np.isnan(c["Fu_ramp"]), (c["need"] - px * c["Fp"]) / cz, c["Fu_ramp"])
        Fu = np.where(c["contact"], Fu, 0.0)
        dx, dz = comp * Fu, -comp * c["Fp"]
    Fz = np.where(c["contact"], -c["Fp"], 0.0)
    ball_x, ball_z = cx + r * nx, cz + r * nz + c["lift"]
    point, pivot_R_base = edge_frame(obj, replace(spec, near_edge_point=RELEASE_EDGE, yaw=0.0), edge)
    point = point + placement * pivot_R_base[0]
    zeros = np.zeros_like(th)

    def to_B(x, z):
        return point + np.column_stack([x, zeros, z]) @ pivot_R_base

    contact_B, ball_B = to_B(cx, cz), to_B(ball_x, ball_z)
    f_B = np.column_stack([Fu, zeros, Fz]) @ pivot_R_base
    w = _sensor_wrench(contact_B, f_B, ball_B)
    t_end = float(c["t"][-1])
    t_ft = _clock(t_end, real.ft_rate_hz, real.clock_jitter_frac, rng)
    t_pose = _clock(t_end, real.pose_rate_hz, real.clock_jitter_frac, rng)
    t_ft, t_pose = np.unique(t_ft), np.unique(t_pose)
    reading = _reading(w, c["t"], t_ft, _offset(obj, real, g, rng), noise, rng)
    k = np.clip(np.searchsorted(c["t"], t_pose, side="right") - 1, 0, len(th) - 1)
    pos = np.column_stack([np.interp(t_pose, c["t"], ball_B[:, j]) for j in range(3)])
    q = Rotation.from_matrix(RELEASE_BASE_R_TIP).as_quat()
    pose = PoseStream(t=t_pose, base_t_tip=pos + rng.normal(size=pos.shape) * noise.pose_sd,
                      base_q_tip=np.tile(q, (len(t_pose), 1)), state=c["state"][k].astype(int))
    truth = {"point": point.tolist(), "axis": pivot_R_base[1].tolist(), "hysteresis_Nm": b, "stop_angle_rad": th_max,
             "press_a_m": a, "press_N": Fp, "skid_frac": skid, "creep_m": creep, "compliance_m_per_N": comp}
    return FtStream(t=t_ft, wrench=reading), pose, truth


def simulate_push(obj: SynthObject, spec: TrialSpec, noise: NoiseModel, real: Realism, rng) -> tuple[FtStream, dict]:
    """Mode 1 in the release's cell: a push at 5 mm/s away from the robot, the table's friction
    varying slowly along the way; only the F/T is recorded. Returns (ft, truth)."""
    g, v = spec.gravity, spec.speed
    kdown = 0.05  # the finger's friction presses down a little: f_down = kdown f_t
    f_slip = obj.mu_t * obj.m * g / (1 - obj.mu_t * kdown)
    t_ramp = f_slip / (spec.contact_stiffness * v)
    parts = [(2.0, "approach"), (t_ramp, "ramp"), (5.0, "slide"), (0.2, "release"), (1.5, "leave")]
    ts, fs, t0 = [], [], 0.0
    for dur, kind in parts:
        n = max(1, int(round(dur * FINE_HZ)))
        u = np.arange(n) / n
        ts.append(t0 + u * dur)
        fs.append({"approach": 0 * u, "ramp": u, "slide": 1 + 0 * u, "release": 1 - u, "leave": 0 * u}[kind])
        t0 += dur
    t, shape = np.concatenate(ts), np.concatenate(fs)
    # slow wobble: a sum of a few sines over the sliding distance, relative SD friction_wobble_rel
    k = rng.uniform(0.2, 1.0, 3)
    ph = rng.uniform(0, 2 * math.pi, 3)
    wob = 1 + real.friction_wobble_rel * np.sqrt(2 / 3) * np.sin(np.outer(t, 2 * math.pi * k) + ph).sum(axis=1)
    f = f_slip * shape * np.where(shape >= 1, wob, 1.0)
    point, pivot_R_base = edge_frame(obj, replace(spec, near_edge_point=RELEASE_EDGE, yaw=0.0), "near")
    u_dir = -pivot_R_base[0]  # into the object, away from the robot
    ball_B = point + np.array([0, 0, spec.push_height]) - u_dir * real.fingertip_radius_m + 0 * t[:, None]
    contact_B = ball_B + real.fingertip_radius_m * u_dir
    f_B = f[:, None] * u_dir - (kdown * f)[:, None] * np.array([0, 0, 1.0])
    w = _sensor_wrench(contact_B, f_B, ball_B)
    t_ft = np.unique(_clock(float(t[-1]), real.ft_rate_hz, real.clock_jitter_frac, rng))
    reading = _reading(w, t, t_ft, _offset(obj, real, g, rng), noise, rng)
    return FtStream(t=t_ft, wrench=reading), {"f_t": f_slip, "f_down": kdown * f_slip}


def synthesize(obj: SynthObject, n_trials: int = 10, seed: int = 0, real: Realism = Realism(),
               noise: NoiseModel = NoiseModel(), spec: TrialSpec = TrialSpec(), push: bool = True) -> SynthDataset:
    """One object's trials in the release's cell, with the release's meta.json (x_c given, its
    error drawn once per object). The push has no pose (SynthDataset.push = (ft, None))."""
    rng = np.random.default_rng(seed)
    push_ft, push_truth = simulate_push(obj, spec, noise, real, rng) if push else (None, None)
    trials, truth = [], {}
    comp = rng.uniform(*real.compliance_m_per_N)  # the object's faces and the tip: the same every trial
    for i in range(n_trials):
        ft, pose, tr = simulate_trial(obj, spec, noise, real, rng, comp=comp)
        trials.append((i + 1, ft, pose, {}))
        truth[i + 1] = tr
    if push_truth:
        truth["push"] = push_truth
    q = Rotation.from_matrix(RELEASE_BASE_R_TIP).as_quat()
    # the cell as the importer describes the release's (the skid and compliance ranges declared
    # there are the ranges drawn here: those terms of the bench are judged on their own model)
    meta = {**press_pull.cell_meta(), "object": obj.name, "gravity": spec.gravity,
            "x_c": {"mean": obj.x_c + rng.normal(0, real.x_c_error_sd_m)},  # given: no SD
            "ground_truth": {"m": obj.m, "z_c": obj.z_c, "x_c": obj.x_c, "mu_t": obj.mu_t, "width": obj.width,
                             "theta_star": math.atan2(obj.x_c, obj.z_c)},
            "synthetic": {"seed": seed, "generator": "fgtip.synth --realism", "base_q_tip": q.tolist()}}
    return SynthDataset(meta=meta, trials=tuple(trials), push=(push_ft, None) if push else None, truth=truth)


def write_release_layout(ds: SynthDataset, directory: str) -> str:
    """The dataset as the public release lays out code/data/<object>/: trial_XX_{ft,pose}.csv.gz
    and push_ft.csv.gz, the release's columns and number formats, no meta.json."""
    os.makedirs(directory, exist_ok=True)
    for idx, ft, pose, _ in ds.trials:
        write_csv(os.path.join(directory, f"trial_{idx:02d}_ft.csv.gz"), FT_COLUMNS,
                  np.column_stack([ft.t, ft.wrench]), ["%.5f"] * 7)
        write_csv(os.path.join(directory, f"trial_{idx:02d}_pose.csv.gz"), POSE_COLUMNS,
                  np.column_stack([pose.t, pose.base_t_tip, pose.base_q_tip, pose.state]), ["%.5f"] + ["%.7f"] * 7 + ["%d"])
    if ds.push is not None:
        ft = ds.push[0]
        write_csv(os.path.join(directory, "push_ft.csv.gz"), FT_COLUMNS, np.column_stack([ft.t, ft.wrench]), ["%.5f"] * 7)
    return directory
