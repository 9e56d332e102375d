"""Where one session trial's time goes: the box's one-trial session (the session bench's trial)
under cProfile, by phase and by function.

    python -m fgtip.bench profile [--objects NAME] [--json FILE]

By phase: the session's own clocks (wall, simulated and physics seconds; no profiler on them).
By function: cProfile's own time per function of the main thread, summed by area of the code
(numpy's, scipy's and Python's built-ins charged to the code that called them), and the
functions with the most own time. cProfile adds a cost to every Python call (about
half again on this code), so its areas are shares, not the trial's wall time; the vision look's
registration runs on a worker thread that cProfile does not follow and shows as the main
thread's wait for it."""
from __future__ import annotations

import cProfile
import os
import pstats
import tempfile
import time

# areas of the code, by the file a function lives in (first match); C functions by name
AREAS = (
    ("physics (pybullet step)", ("stepSimulation",)),
    ("vision look: waiting for the worker", ("acquire",)),
    ("rendering (pybullet)", ("getCameraImage",)),
    ("pybullet queries and commands", ("getJointState", "getLinkState", "getContactPoints", "setJointMotor",
                                       "getMatrixFromQuaternion", "getBasePosition", "getDynamicsInfo")),
    ("F/T sensor model", ("drivers/sim/ft_sensor.py", "drivers/sim/world.py")),
    ("servo: IK and the law", ("core/models/irb120.py", "core/models/so3.py", "drivers/servo_law.py",
                               "drivers/sim/robot.py")),
    ("session loop, recorder, live load", ("fgtip/session/", "planner/arc.py", "core/models/frames.py",
                                           "core/models/tool_gravity.py", "core/models/vec3.py")),
    ("streaming posterior", ("fgtip/streaming.py",)),
    ("estimation", ("fgtip/graph/", "fgtip/estimator.py", "fgtip/preprocess/", "fgtip/crb.py", "gtsam")),
    ("perception", ("fgtip/perception/", "open3d", "drivers/sim/camera.py")),
    ("planner", ("planner/", "casadi")),
    ("writing the trial files", ("core/trial/", "gzip", "zlib", "savetxt", "_npyio")),
    ("numpy and scipy internals", ("numpy/", "scipy/", "numpy.")),
)


LIBRARY = ("numpy and scipy internals", "other")  # charged to the code that called them


def _area(filename: str, name: str) -> str:
    where = f"{filename}:{name}"
    for area, keys in AREAS:
        if any(k in where for k in keys):
            return area
    return "other"


def _areas(stats: pstats.Stats) -> dict[str, float]:
    """Own time per area, library functions' own time charged to their callers' areas in
    proportion to the time each caller spent in them (up the call graph until fgtip's code)."""
    table = stats.stats
    own = {f: _area(f[0], f[2]) for f in table}
    memo: dict = {}

    def shares(f, depth: int = 0) -> dict[str, float]:
        a = own[f]
        if a not in LIBRARY or depth > 30:
            return {a: 1.0}
        if f in memo:
            return memo[f]
        memo[f] = {a: 1.0}  # a recursion back to f: its own area
        callers = {c: v[2] for c, v in table[f][4].items() if c in table and v[2] > 0}
        total = sum(callers.values())
        if total > 0:
            out: dict[str, float] = {}
            for c, tt in callers.items():
                for k, x in shares(c, depth + 1).items():
                    out[k] = out.get(k, 0.0) + x * tt / total
            memo[f] = out
        return memo[f]

    areas: dict[str, float] = {}
    for f, (_, _, tottime, _, _) in table.items():
        for k, x in shares(f).items():
            areas[k] = areas.get(k, 0.0) + x * tottime
    return areas


def run(objects=("box",), seed: int = 0) -> dict:
    from fgtip.bench.session import DEFAULT_POSES, run_one
    name = objects[0]
    if name not in DEFAULT_POSES:
        raise SystemExit(f"fgtip.bench profile: --objects: one of {', '.join(DEFAULT_POSES)}, got {name!r}")
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        prof.enable()
        try:
            row = run_one(name, DEFAULT_POSES[name], 1, seed, os.path.join(out, name))
        finally:
            prof.disable()
    wall = time.perf_counter() - t0
    stats = pstats.Stats(prof)
    areas = _areas(stats)
    functions = []
    for (filename, _, fn), (_, ncalls, tottime, _, _) in stats.stats.items():
        a = _area(filename, fn)
        functions.append({"function": f"{os.path.relpath(filename) if filename.startswith('/') else filename}:{fn}",
                          "calls": ncalls, "own_s": tottime, "area": a})
    functions.sort(key=lambda f: -f["own_s"])
    total = sum(areas.values())
    return {"object": name, "wall_s_profiled": wall, "wall_s_unprofiled": row["wall_s"], "sim_s": row["sim_time_s"],
            "phases": row["phases"], "areas": dict(sorted(areas.items(), key=lambda kv: -kv[1])),
            "total_own_s": total, "functions": functions[:20]}


def report(r: dict) -> str:
    lines = [f"One session trial on the {r['object']} ({r['sim_s']:.0f} s simulated)",
             "by phase, the session's own clocks (run under the profiler: wall times are inflated, sim and physics are not):",
             f"  {'phase':<17} {'wall s':>7} {'sim s':>7} {'physics s':>10}"]
    for name, p in r["phases"].items():
        lines.append(f"  {name:<17} {p['wall_s']:>7.2f} {p.get('sim_s', 0.0):>7.1f} {p.get('physics_wall_s', 0.0):>10.2f}")
    lines.append(f"by area of the code, cProfile's own time with the library calls it made (main thread, "
                 f"{r['total_own_s']:.1f} s profiled):")
    for a, s in r["areas"].items():
        lines.append(f"  {a:<40} {s:>6.2f} s {100 * s / r['total_own_s']:>5.1f} %")
    lines.append("the functions with the most own time:")
    for f in r["functions"][:12]:
        lines.append(f"  {f['own_s']:>6.2f} s {f['calls']:>8} calls  {f['function']}")
    return "\n".join(lines)
