"""Sim cell benchmark: how much faster than real time the pybullet cell runs a scripted
press-and-pull, per phase, beside the rate of its physics alone in the same run.

Two physics figures, both measured in the run itself:
- in the phase: the wall time spent inside stepSimulation during that phase (SimWorld counts
  it), so the ceiling of that very phase, contacts and all; cell/physics is the share of the
  phase's wall time that is physics;
- at rest: bare stepSimulation for 5 s of sim after the trial (the object on the table, the arm
  retracted, no Python control), the figure earlier versions printed; it has no finger contact,
  so it is cheaper than a contact phase's physics and overstates that ceiling."""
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


def _rates(sim_s: float, wall_s: float, physics_s: float) -> dict:
    """A phase's clocks and the rates from them (nan where a clock did not move)."""
    nan = float("nan")
    return {"sim_s": sim_s, "wall_s": wall_s, "physics_wall_s": physics_s,
            "realtime_factor": sim_s / wall_s if wall_s > 0 else nan,
            "physics_realtime_factor": sim_s / physics_s if physics_s > 0 else nan,
            "cell_over_physics": physics_s / wall_s if wall_s > 0 else nan}


def _phase_rates(clock: list) -> dict:
    """Contact (from the touch to the end of the return: the descent through air is not
    contact) and the retract, from the recorder's (label, sim, wall, physics) marks."""
    at = {label: (t, w, p) for label, t, w, p in clock}  # each label once per run
    spans = {"contact": ("touch", STATE_RETRACT), "retract": (STATE_RETRACT, -1)}
    return {name: _rates(*(at[b][i] - at[a][i] for i in range(3))) for name, (a, b) in spans.items()}


def _physics_at_rest(world: SimWorld, steps: int = 5000) -> float:
    """Real-time factor of bare stepSimulation in this world now (no callbacks, no control)."""
    t0 = time.perf_counter()
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=world.client)
    return steps * world.settings.timestep_s / (time.perf_counter() - t0)


def run_object(name: str, seed: int = 0) -> dict:
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=seed)
    rob = SimRobot(w, ft)
    spec = load_spec(name)
    t0, s0, p0 = time.perf_counter(), w.time, w.physics_wall_s
    rob.move_to(scripted.tip_pose(np.array([0.40, 0.0, spec.top_height + 0.06])), 0.1)
    approach = _rates(w.time - s0, time.perf_counter() - t0, w.physics_wall_s - p0)
    obj = place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    clock: list = []
    scripted.run(w, rob, ft, obj, clock=clock)
    r = {"object": name, "approach": approach, **_phase_rates(clock), "physics_at_rest_realtime_factor": _physics_at_rest(w)}
    w.close()
    return r


def run(objects=("box", "flashlight")) -> dict:
    rows = [run_object(n) for n in objects]
    return {"objects": rows,
            "contact_realtime_factor_min": min(r["contact"]["realtime_factor"] for r in rows),
            "contact_over_physics_min": min(r["contact"]["cell_over_physics"] for r in rows),
            "timestep_s": WorldSettings().timestep_s}


def report(r: dict) -> str:
    lines = ["sim cell: scripted press-and-pull, noise on; real-time factor = sim s / wall s; physics = the wall",
             "time inside stepSimulation in that phase; cell/physics = the share of the phase's wall time that is physics",
             f"{'object':<11} {'phase':<9} {'sim s':>6} {'wall s':>7} {'cell':>8} {'physics':>8} {'cell/physics':>13}"]
    for o in r["objects"]:
        for phase in ("approach", "contact", "retract"):
            p = o[phase]
            lines.append(f"{o['object']:<11} {phase:<9} {p['sim_s']:>6.1f} {p['wall_s']:>7.2f} {p['realtime_factor']:>7.2f}x "
                         f"{p['physics_realtime_factor']:>7.2f}x {p['cell_over_physics']:>13.2f}")
        lines.append(f"{o['object']:<11} physics at rest after the trial (no finger contact, no control): "
                     f"{o['physics_at_rest_realtime_factor']:.1f}x")
    lines.append(f"contact: at least {r['contact_realtime_factor_min']:.2f}x real time, at least "
                 f"{100 * r['contact_over_physics_min']:.0f} % of the physics rate of the same phase "
                 f"(physics at {1 / r['timestep_s']:.0f} Hz, F/T 500 Hz, servo 250 Hz)")
    return "\n".join(lines)
