"""Procedural objects for sweeps, as single-body URDFs with a mesh collision (a pybullet primitive
cylinder slides under a press: scenes' admissibility notes): boxes and upright cylinders whose
bottom edges are rounded by a fillet of 0-20 mm (the base's roundness), the CoM anywhere inside.

The frame {P} is scenes.objects': z up from the table, the footprint's bounding-box centre at the
origin, the near edge at x_P = +W/2; the CoM is x_c = x_c_frac W in from the near edge and
z_c = z_c_frac H up, at y = 0. The inertia is the mesh's at uniform density about its centroid,
carried to that CoM unchanged (as scenes.random_objects'; any such tensor is physical). The truth is the parameters' m, x_c, z_c,
mu_t: with a fillet the body rolls on it, so x_c from the rounded edge is what a user would call
it and what the sweep measures the estimate against."""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass

import numpy as np

SHAPES = ("box", "cylinder")
MU_F_CELL = 0.9  # drivers.sim.world.WorldSettings().finger_friction: the cell's own
ARC_SEGMENTS = 8  # per quarter circle of a fillet
RIM_SEGMENTS = 48  # around a cylinder


@dataclass(frozen=True)
class Params:
    """One swept object and where it stands (SI; fractions of the extent)."""

    shape: str = "box"  # box | cylinder (diameter W)
    W: float = 0.10  # [m] along the tipping direction x_P, 0.04-0.30
    D: float = 0.10  # [m] along the edge (box only), 0.04-0.30
    H: float = 0.25  # [m] 0.08-0.50
    fillet_mm: float = 0.0  # [mm] the bottom edges' radius, 0 to a quarter of min(W, D, H)
    m: float = 0.7  # [kg] 0.1-6
    x_c_frac: float = 0.5  # the CoM from the near edge, a fraction of W in (0.05, 0.95)
    z_c_frac: float = 0.45  # the CoM's height, a fraction of H in (0.05, 0.95)
    mu_t: float = 0.3  # object-table friction (the URDF's; the cell's table has 1), 0.05-1
    mu_f: float = MU_F_CELL  # fingertip-object friction (the sim cell's finger set to it), 0.1-1.5
    x: float = 0.45  # [m] {P} in {B}
    y: float = 0.0  # [m]
    yaw: float = 0.0  # [rad]

    def __post_init__(self):
        lims = {"W": (0.04, 0.30), "D": (0.04, 0.30), "H": (0.08, 0.50), "m": (0.1, 6.0), "x_c_frac": (0.05, 0.95),
                "z_c_frac": (0.05, 0.95), "mu_t": (0.05, 1.0), "mu_f": (0.1, 1.5)}
        if self.shape not in SHAPES:
            raise ValueError(f"shape = {self.shape!r}: one of {', '.join(SHAPES)}")
        for k, (lo, hi) in lims.items():
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and lo <= v <= hi):
                raise ValueError(f"{k} = {v!r} must be a number in [{lo}, {hi}]")
        r_max = 1e3 * min(self.W, self.D if self.shape == "box" else self.W, self.H) / 4
        if not (0 <= self.fillet_mm <= r_max):
            raise ValueError(f"fillet_mm = {self.fillet_mm!r} must be in [0, {r_max:.1f}] (a quarter of the smallest extent)")

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def x_c(self) -> float:
        return self.x_c_frac * self.W

    @property
    def z_c(self) -> float:
        return self.z_c_frac * self.H

    @property
    def com(self) -> np.ndarray:
        return np.array([self.W / 2 - self.x_c, 0.0, self.z_c])

    def truth(self) -> dict:
        return {"m": self.m, "x_c": self.x_c, "z_c": self.z_c, "mu_t": self.mu_t}

    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


def _profile(half: float, H: float, r: float) -> np.ndarray:
    """A half cross-section (u from 0 out to half, z up), its bottom corner rounded by r. shape=(k, 2)."""
    a = np.linspace(-math.pi / 2, 0.0, ARC_SEGMENTS + 1) if r > 0 else np.array([])
    arc = np.column_stack([half - r + r * np.cos(a), r + r * np.sin(a)]) if r > 0 else np.array([[half, 0.0]])
    return np.vstack([[0.0, 0.0], arc, [half, H], [0.0, H]])


def mesh(p: Params):
    """The object as a watertight convex trimesh.Trimesh in {P}."""
    import trimesh
    r = p.fillet_mm / 1e3
    if p.shape == "box":
        # the bottom edges along y rounded in x-z, and those along x rounded in y-z: the hull of both sweeps
        px = _profile(p.W / 2, p.H, r)
        py = _profile(p.D / 2, p.H, r)
        pts = [np.column_stack([s * u, np.full(len(u), t * (p.D / 2 - r)), z]) for s in (-1, 1) for t in (-1, 1)
               for u, z in [px.T]]
        pts += [np.column_stack([np.full(len(u), s * (p.W / 2 - r)), t * u, z]) for s in (-1, 1) for t in (-1, 1)
                for u, z in [py.T]]
        pts += [np.array([[s * p.W / 2, t * p.D / 2, p.H] for s in (-1, 1) for t in (-1, 1)])]
        v = np.vstack(pts)
    else:
        prof = _profile(p.W / 2, p.H, r)
        a = np.linspace(0, 2 * math.pi, RIM_SEGMENTS, endpoint=False)
        v = np.vstack([np.column_stack([u * np.cos(a), u * np.sin(a), np.full_like(a, z)]) for u, z in prof])
    m = trimesh.convex.convex_hull(v)
    if not (m.is_watertight and m.volume > 0):
        raise ValueError(f"the {p.shape}'s mesh is not a closed solid")
    return m


def write_urdf(p: Params, out: str, name: str = "object") -> str:
    """The URDF and its OBJ in out (created); returns the URDF's path."""
    import xml.etree.ElementTree as ET

    from core.models.rigid_body import physical_violations
    mo = mesh(p)
    I = p.m * np.asarray(mo.moment_inertia) / mo.volume  # uniform density, about its centroid, carried to the CoM
    bad = physical_violations(p.m, I, p.com, mo)
    if bad:
        raise ValueError(f"{name}: {bad[0]}")
    os.makedirs(out, exist_ok=True)
    mo.export(os.path.join(out, f"{name}.obj"))
    robot = ET.Element("robot", name=name)
    link = ET.SubElement(robot, "link", name="body")
    c = ET.SubElement(link, "contact")
    ET.SubElement(c, "lateral_friction", value=f"{p.mu_t:.6g}")
    ET.SubElement(c, "rolling_friction", value="0")
    ET.SubElement(c, "spinning_friction", value="0.001")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.6f}" for x in p.com))
    ET.SubElement(inertial, "mass", value=f"{p.m:.6g}")
    ET.SubElement(inertial, "inertia", ixx=f"{I[0, 0]:.6g}", iyy=f"{I[1, 1]:.6g}", izz=f"{I[2, 2]:.6g}",
                  ixy=f"{I[0, 1]:.6g}", ixz=f"{I[0, 2]:.6g}", iyz=f"{I[1, 2]:.6g}")
    for kind in ("visual", "collision"):
        ET.SubElement(ET.SubElement(ET.SubElement(link, kind), "geometry"), "mesh", filename=f"{name}.obj")
    path = os.path.join(out, f"{name}.urdf")
    with open(path, "w") as f:
        f.write(ET.tostring(robot, encoding="unicode"))
    return path

