"""python -m fgtip.export RUN_DIR [--format urdf,mjcf,usd] [--samples N] [--out DIR] [--seed S]
[--inertia IXX,IYY,IZZ[,IXY,IXZ,IYZ]] [--mu-t MU] [--check] [--replay] [--render FILE.png]

Write a measured object as sim-ready assets: DIR/object.urdf (pybullet), object.xml (MuJoCo),
object.usda (USD, UsdPhysics), the mesh they share (meshes/object.obj), with --samples N draws
from the posterior in DIR/samples/ and DIR/manifest.json listing every file and each draw's
values; --check and --replay run it in pybullet and MuJoCo (exit 1 outside their bars).
RUN_DIR: a session's output directory (report.json and perception_clouds.npz)."""
from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

from core.cli import OneLineParser, quiet_native_stderr
from core.errors import FgtipError
from fgtip.export.asset import ExportError, body, geometry_from_clouds, posterior_of, pybullet_collision_mesh, read_report
from fgtip.export.samples import posterior_draws

PROG = "fgtip.export"
FORMATS = {"urdf": ".urdf", "mjcf": ".xml", "usd": ".usda"}
SCHEMA = "fgtip.export/1"


def parser() -> OneLineParser:
    ap = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[1])
    ap.add_argument("run", metavar="RUN_DIR", help="a session's output directory")
    ap.add_argument("--format", default="urdf,mjcf,usd", help="comma-separated: urdf, mjcf, usd (default all)")
    ap.add_argument("--samples", type=int, default=0, metavar="N", help="also N draws from the posterior (default 0)")
    ap.add_argument("--out", metavar="DIR", help="output directory (default RUN_DIR/export)")
    ap.add_argument("--seed", type=int, default=0, help="of the draws (default 0)")
    ap.add_argument("--inertia", metavar="IXX,IYY,IZZ[,IXY,IXZ,IYZ]",
                    help="a known inertia about the CoM in {P} [kg m^2] instead of the uniform-density one")
    ap.add_argument("--mu-t", type=float, metavar="MU", help="a friction coefficient where the run measured none")
    ap.add_argument("--replay", action="store_true",
                    help="replay every trial's recorded press-and-pull on the asset in pybullet and MuJoCo "
                         "(DIR/replay.json, replay.png)")
    ap.add_argument("--render", metavar="FILE.png", help="a picture of the asset in pybullet, standing and tipped to theta*")
    ap.add_argument("--check", action="store_true",
                    help="load the written URDF in pybullet and MJCF in MuJoCo and tip and push each (fgtip.export.behaviour)")
    return ap


def parse_formats(text: str) -> list[str]:
    out = [f.strip() for f in text.split(",") if f.strip()]
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ExportError(f"--format: {','.join(bad) or repr(text)}: not one of {', '.join(FORMATS)}")
    return out


def parse_inertia(text: str | None) -> np.ndarray | None:
    if text is None:
        return None
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise ExportError(f"--inertia: {text!r}: expected 3 or 6 numbers") from None
    if len(v) not in (3, 6):
        raise ExportError(f"--inertia: {text!r}: expected 3 or 6 numbers, got {len(v)}")
    ixx, iyy, izz, ixy, ixz, iyz = v + [0.0] * (6 - len(v))
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def write_body(b, geometry, out_dir: str, stem: str, formats: list[str], mesh_rel: str, mesh_bytes: bytes,
               collision_rel: str) -> dict:
    """The body's files in out_dir, by format -> path. mesh_rel, collision_rel: the mesh and
    pybullet's collision mesh relative to out_dir; mesh_bytes the mesh's content."""
    from fgtip.export.mjcf import mjcf_text
    from fgtip.export.urdf import urdf_text
    from fgtip.export.usd import write_usd
    files = {}
    for f in formats:
        path = os.path.join(out_dir, stem + FORMATS[f])
        if f == "urdf":
            with open(path, "w") as fh:
                fh.write(urdf_text(b, mesh_rel, collision_rel))
        elif f == "mjcf":
            with open(path, "w") as fh:
                fh.write(mjcf_text(b, mesh_rel, mesh_bytes))
        else:
            write_usd(path, b, geometry.mesh)
        files[f] = path
    return files


def body_record(b) -> dict:
    return {**b.values.as_dict(), "com": [float(c) for c in b.com], "inertia": b.inertia.tolist()}


def export(run: str, out: str, formats: list[str], samples: int = 0, seed: int = 0,
           inertia: np.ndarray | None = None, mu_t: float | None = None) -> dict:
    """Write the assets; returns the manifest (also written as out/manifest.json)."""
    rep = read_report(run)
    report_path = os.path.join(run, "report.json")
    mean, cov, names = posterior_of(rep, report_path, mu_t, need_cov=samples > 0)
    geometry = geometry_from_clouds(os.path.join(run, "perception_clouds.npz"))
    name = str(rep.get("object") or "object")
    source = os.path.relpath(os.path.abspath(run), os.path.abspath(out))  # where the run is, from the assets
    b = body(name, mean, geometry, inertia, source=source)
    draws, refused = posterior_draws(mean, cov, names, geometry, samples, seed, name, inertia) if samples else ([], 0)
    try:
        os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
        mesh_bytes = geometry.mesh.export(file_type="obj").encode()
        with open(os.path.join(out, "meshes", "object.obj"), "wb") as fh:
            fh.write(mesh_bytes)
        if "urdf" in formats:
            pybullet_collision_mesh(geometry).export(os.path.join(out, "meshes", "object_pybullet_collision.obj"))
        files = write_body(b, geometry, out, "object", formats, "meshes/object.obj", mesh_bytes,
                           "meshes/object_pybullet_collision.obj")
        records = []
        old = os.path.join(out, "samples")
        for f in (os.listdir(old) if os.path.isdir(old) else []):  # an earlier export's draws: not this posterior's
            if f.startswith("draw_"):
                os.remove(os.path.join(old, f))
        if draws:
            os.makedirs(os.path.join(out, "samples"), exist_ok=True)
        for i, d in enumerate(draws):
            f = write_body(d, geometry, os.path.join(out, "samples"), f"draw_{i:03d}", formats, "../meshes/object.obj",
                           mesh_bytes, "../meshes/object_pybullet_collision.obj")
            records.append({"index": i, **body_record(d), "files": {k: os.path.relpath(v, out) for k, v in f.items()}})
        manifest = {
            "schema": SCHEMA, "object": name, "source": os.path.join(source, "report.json"),
            "frame": ("{P}: origin on the table at the footprint outline's centroid, z up, x horizontal towards "
                      "the near edge (the first tipped, facing the robot), y = z x x; metres"),
            "near_edge_x": geometry.e_near, "top_height": geometry.top_height, "width": geometry.width,
            "base_T_object_at_perception": geometry.base_T_object.tolist(),
            "mean": {**body_record(b), "files": {k: os.path.relpath(v, out) for k, v in files.items()}},
            "mesh": "meshes/object.obj", "note": b.note,
            "meshes": {"visual": "meshes/object.obj",
                       **({"pybullet_collision": "meshes/object_pybullet_collision.obj"} if "urdf" in formats else {})},
            "posterior": {"names": names, "covariance": np.asarray(cov).tolist()},
            "samples": {"n": len(draws), "seed": seed, "refused": refused, "draws": records},
        }
        with open(os.path.join(out, "manifest.json"), "w") as fh:
            json.dump(manifest, fh, indent=1)
    except OSError as e:
        raise ExportError(f"--out: cannot write {e.filename or out} ({e.strerror})") from None
    except Exception as e:  # pxr's Tf.ErrorException (a bad prim name or path) has no base of its own
        if type(e).__module__.startswith("pxr"):
            raise ExportError(f"--out: USD could not write {out} ({str(e).strip().splitlines()[-1]})") from None
        raise
    return manifest


def _quiet_mujoco() -> None:
    """MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory; the
    checks read its warning counters instead (an unstable replay is named in the output)."""
    import mujoco
    mujoco.set_mju_user_warning(lambda _msg: None)


def main(argv: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    try:
        a = parser().parse_args(argv)
        formats = parse_formats(a.format)
        if a.samples < 0:
            raise ExportError(f"--samples: {a.samples}: must be >= 0")
        if a.mu_t is not None and not a.mu_t > 0:
            raise ExportError(f"--mu-t: {a.mu_t}: must be > 0")
        if not os.path.isdir(a.run):
            raise ExportError(f"{a.run}: not a directory")
        if (a.check or a.replay) and not {"urdf", "mjcf"} & set(formats):
            raise ExportError(f"--check and --replay load the URDF and the MJCF: --format {a.format} writes neither")
        if a.render and ("urdf" not in formats or not a.render.lower().endswith(".png")):
            raise ExportError(f"--render {a.render}: needs a .png path and urdf in --format")
        out = a.out or os.path.join(a.run, "export")
        man = export(a.run, out, formats, a.samples, a.seed, parse_inertia(a.inertia), a.mu_t)
        check = replayed = None
        if a.check or a.replay:
            _quiet_mujoco()
        if a.render:
            from fgtip.export.figures import render_pybullet
            try:
                with quiet_native_stderr():
                    render_pybullet(os.path.join(out, man["mean"]["files"]["urdf"]), a.render,
                                    (0.0, math.degrees(math.atan2(man["mean"]["x_c"], man["mean"]["z_c"]))),
                                    man["near_edge_x"])
            except (OSError, ValueError) as e:
                raise ExportError(f"--render {a.render}: cannot write it ({e})") from None
        if a.replay:
            replayed = replay(a.run, out, man)
        if a.check:
            from fgtip.export.behaviour import check_files
            with quiet_native_stderr():  # pybullet's build-time line
                check = check_files(out, man)
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    m = man["mean"]
    print(f"{man['object']}: m {m['m']:.4f} kg, CoM ({m['com'][0]:.4f}, {m['com'][1]:.4f}, {m['com'][2]:.4f}) m in {{P}}, "
          f"mu_t {m['mu_t']:.4f}; {', '.join(formats)}; {man['samples']['n']} draws -> {out} "
          f"({time.perf_counter() - t0:.1f} s)")
    if replayed is not None:
        for line in replayed["lines"]:
            print("  " + line)
    if check is not None:
        for line in check["lines"]:
            print("  " + line)
    if (check is not None and not check["ok"]) or (replayed is not None and not replayed["ok"]):
        return 1
    return 0


def replay(run: str, out: str, man: dict) -> dict:
    """fgtip.export.replay on every trial, its summary in out/replay.json, its figure in out/replay.png."""
    from fgtip.export.figures import replay_figure
    from fgtip.export.replay import TOLERANCE_REL, compare, replay_run
    with quiet_native_stderr():
        rows = replay_run(run, out, man)
    summary = compare(rows, man)
    lines, ok = [], True
    for idx, s in summary.items():
        ts, rms = s["theta_star_deg"], s["rms_rel"]
        good = bool(rms) and all(v is not None and v <= TOLERANCE_REL for v in rms.values()) and not s["unstable"] and \
            all(abs(v - ts["recorded"]) <= 0.5 for v in ts.values())
        s["within_tolerance"] = good
        ok &= good
        lines.append(f"replay trial {idx:02d} ({s['edge']}): theta* " + ", ".join(f"{k} {v:.2f}" for k, v in ts.items())
                     + " deg; binned RMS " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in rms.items() if v is not None)
                     + f" of m g x_arm (bar {100 * TOLERANCE_REL:.0f} %, theta* 0.5 deg)"
                     + (f"; {', '.join(s['unstable'])} went unstable" if s["unstable"] else "")
                     + f": {'ok' if good else 'OUTSIDE'}")
    try:
        with open(os.path.join(out, "replay.json"), "w") as fh:
            json.dump({"tolerance_rel": TOLERANCE_REL, "trials": {str(k): v for k, v in summary.items()}}, fh, indent=1)
        replay_figure(rows, os.path.join(out, "replay.png"), summary)
    except OSError as e:
        raise ExportError(f"--out: cannot write {e.filename or out} ({e.strerror})") from None
    return {"ok": ok, "lines": lines, "summary": summary}


if __name__ == "__main__":
    sys.exit(main())
