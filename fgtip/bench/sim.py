"""Sim cell benchmark: how much faster than real time the pybullet cell runs a scripted
press-and-pull, per phase, next to the physics alone (stepSimulation with the same scene and
no Python control) measured in the same run as the ceiling."""
from __future__ import annotations

import time

import numpy as np
import pybullet as pb

from core.noise import NoiseModel
from core.trial.records import STATE_RETRACT
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld, WorldSettings
from scenes import scripted
from scenes.cell import place
from scenes.objects import load_spec


def _phase_factors(clock: list) -> dict:
    """sim seconds / wall seconds for contact (from the touch to the end of the return: the
    descent through air is not contact) and the retract."""
    at = {label: (t, w) for label, t, w in clock}  # each label once per run
    spans = {"contact": ("touch", STATE_RETRACT), "retract": (STATE_RETRACT, -1)}
    out = {}
    for name, (a, b) in spans.items():
        sim, wall = at[b][0] - at[a][0], at[b][1] - at[a][1]
        out[name] = {"sim_s": sim, "wall_s": wall, "realtime_factor": sim / wall if wall > 0 else float("nan")}
    return out


def _physics_only(world: SimWorld, steps: int = 5000) -> float:
    """Real-time factor of bare stepSimulation in this world (no callbacks, no control)."""
    t0 = time.perf_counter()
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=world.client)
    return steps * world.settings.timestep_s / (time.perf_counter() - t0)


def run_object(name: str, seed: int = 0) -> dict:
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=seed)
    rob = SimRobot(w, ft)
    spec = load_spec(name)
    t0, s0 = time.perf_counter(), w.time
    rob.move_to(scripted.tip_pose(np.array([0.40, 0.0, spec.top_height + 0.06])), 0.1)
    approach = {"sim_s": w.time - s0, "wall_s": time.perf_counter() - t0}
    approach["realtime_factor"] = approach["sim_s"] / approach["wall_s"]
    obj = place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    clock: list = []
    scripted.run(w, rob, ft, obj, clock=clock)
    r = {"object": name, "approach": approach, **_phase_factors(clock), "physics_only_realtime_factor": _physics_only(w)}
    w.close()
    return r


def run(objects=("box", "flashlight")) -> dict:
    rows = [run_object(n) for n in objects]
    return {"objects": rows,
            "contact_realtime_factor_min": min(r["contact"]["realtime_factor"] for r in rows),
            "timestep_s": WorldSettings().timestep_s}


def report(r: dict) -> str:
    lines = ["sim cell: scripted press-and-pull, noise on; real-time factor = sim s / wall s",
             f"{'object':<11} {'approach':>9} {'contact':>9} {'(sim s)':>8} {'retract':>9} {'physics only':>13} "
             f"{'contact/physics':>16}"]
    for o in r["objects"]:
        c = o["contact"]
        lines.append(f"{o['object']:<11} {o['approach']['realtime_factor']:>8.2f}x {c['realtime_factor']:>8.2f}x "
                     f"{c['sim_s']:>8.1f} {o['retract']['realtime_factor']:>8.2f}x "
                     f"{o['physics_only_realtime_factor']:>12.1f}x "
                     f"{c['realtime_factor'] / o['physics_only_realtime_factor']:>16.2f}")
    lines.append(f"minimum during contact: {r['contact_realtime_factor_min']:.2f}x real time "
                 f"(physics at {1 / r['timestep_s']:.0f} Hz, F/T 500 Hz, servo 250 Hz)")
    return "\n".join(lines)
