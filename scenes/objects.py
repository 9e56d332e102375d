"""The paper's four objects as URDF written here, and any single-body URDF as an object.

Each object is described in its own frame {P}: z up from the table, x_P pointing from the CoM
towards the near edge (the one that faces the robot when the object sits at yaw 0 in front of
it), so the near edge is the line x_P = e_near on the table. Ground truth comes from the
inertial (m, CoM) and the contact friction (mu_t); x_c is the horizontal distance from the near
edge to the CoM, width the footprint's extent along x_P."""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.errors import FgtipError


class ObjectError(FgtipError):
    """An object name or URDF that cannot be used."""


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    urdf: str  # URDF text
    meshes: dict  # file name -> OBJ text, written beside the URDF
    m: float
    x_c: float
    z_c: float
    mu_t: float
    top_height: float
    width: float
    near_edge_x: float  # x_P of the near edge [m]
    source: str | None = None  # the URDF file it was read from (its meshes resolve beside it); None: written here

    def truth(self) -> dict:
        return {"m": self.m, "z_c": self.z_c, "x_c": self.x_c, "mu_t": self.mu_t,
                "top_height": self.top_height, "width": self.width}


def _inertial(m, com, I) -> str:
    return (f'<inertial><origin xyz="{com[0]:.6f} {com[1]:.6f} {com[2]:.6f}"/><mass value="{m}"/>'
            f'<inertia ixx="{I[0]:.6g}" iyy="{I[1]:.6g}" izz="{I[2]:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _box_inertia(m, a, b, c):
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _urdf(name, mu, inertial, shapes, rgba) -> str:
    """shapes: (geometry xml, origin xyz) pairs, each used for visual and collision."""
    body = "".join(f'<visual><origin xyz="{o[0]} {o[1]} {o[2]}"/><geometry>{g}</geometry>'
                   f'<material name="m{i}"><color rgba="{rgba}"/></material></visual>'
                   f'<collision><origin xyz="{o[0]} {o[1]} {o[2]}"/><geometry>{g}</geometry></collision>'
                   for i, (g, o) in enumerate(shapes))
    return (f'<?xml version="1.0"?><robot name="{name}"><link name="body">'
            f'<contact><lateral_friction value="{mu}"/><rolling_friction value="0"/><spinning_friction value="0.001"/></contact>'
            f'{inertial}{body}</link></robot>')


def _prism_obj(outline: np.ndarray, height: float) -> str:
    """OBJ text of a vertical prism over a closed (x, y) outline (counter-clockwise)."""
    n = len(outline)
    v = [f"v {x:.6f} {y:.6f} 0" for x, y in outline] + [f"v {x:.6f} {y:.6f} {height:.6f}" for x, y in outline]
    f = [f"f {i + 1} {(i + 1) % n + 1} {(i + 1) % n + n + 1} {i + n + 1}" for i in range(n)]
    f.append("f " + " ".join(str(i + 1) for i in reversed(range(n))))
    f.append("f " + " ".join(str(i + n + 1) for i in range(n)))
    return "\n".join(v + f) + "\n"


def _revolved_obj(profile: list[tuple[float, float]], segments: int = 48) -> str:
    """OBJ of a solid of revolution about z from (r, z) profile points, bottom to top."""
    v, f = [], []
    for r, z in profile:
        for k in range(segments):
            a = 2 * math.pi * k / segments
            v.append(f"v {r * math.cos(a):.6f} {r * math.sin(a):.6f} {z:.6f}")
    for i in range(len(profile) - 1):
        for k in range(segments):
            a, b = i * segments + k + 1, i * segments + (k + 1) % segments + 1
            f.append(f"f {a} {b} {b + segments} {a + segments}")
    f.append("f " + " ".join(str(k + 1) for k in reversed(range(segments))))
    top = (len(profile) - 1) * segments
    f.append("f " + " ".join(str(top + k + 1) for k in range(segments)))
    return "\n".join(v + f) + "\n"


def box() -> ObjectSpec:
    """Hollow acrylic box: 0.10 m footprint, 0.30 m tall, 0.676 kg (walls: inertia of a shell)."""
    m, a, h = 0.676, 0.10, 0.30
    I = tuple(1.6 * i for i in _box_inertia(m, a, a, h))  # a thin-walled box is ~1.6x a solid one
    urdf = _urdf("box", 0.156, _inertial(m, (0, 0, 0.15), I), [(f'<box size="{a} {a} {h}"/>', (0, 0, h / 2))],
                 "0.8 0.9 1.0 0.6")
    return ObjectSpec("box", urdf, {}, m, 0.050, 0.150, 0.156, h, a, a / 2)


def heart_outline(length: float, n_arc: int = 40) -> np.ndarray:
    """A heart as drawn and printed: a square standing on a corner (the point) with a half
    circle on each upper side (the lobes), length [m] from the point to the lobes' tops. Lobes
    towards +x, point towards -x; counter-clockwise, centred on its bounding box. shape=(2 n_arc, 2).
    (The classic parametric curve 16 sin^3 t ... ends in a concave needle, 0.7 mm wide 2 mm from
    its end: no print holds it and no depth camera resolves it.)"""
    a = length / (0.75 * math.sqrt(2) + 0.5)  # the square's side
    c = 0.75 * math.sqrt(2) * a  # lobe centres' x; their y = +-a / (2 sqrt 2), radius a / 2
    d = a / (2 * math.sqrt(2))
    lower = np.radians(np.linspace(225.0, 405.0, n_arc))  # around (c, -d), from the -y vertex to the top
    upper = np.radians(np.linspace(-45.0, 135.0, n_arc))  # around (c, +d), from the top to the +y vertex
    pts = np.vstack([[0.0, 0.0],
                     np.column_stack([c + a / 2 * np.cos(lower), -d + a / 2 * np.sin(lower)]),
                     np.column_stack([c + a / 2 * np.cos(upper[1:]), d + a / 2 * np.sin(upper[1:])])])
    return pts - (pts.max(axis=0) + pts.min(axis=0)) / 2


def heart() -> ObjectSpec:
    """3D-printed heart-shaped prism, 0.20 m tall, standing on its heart face, lobes to the robot:
    it tips over the line across both lobes, 0.1146 m from its point. m 0.239 kg; CoM 0.0458 m
    from that edge (a uniform print has 0.0464), 0.10 m up."""
    m, h = 0.239, 0.20
    outline = heart_outline(0.1146)
    near = float(outline[:, 0].max())
    com = (near - 0.0458, 0.0, 0.100)
    wy = np.ptp(outline[:, 1])
    I = _box_inertia(m, np.ptp(outline[:, 0]) * 0.8, wy * 0.8, h)
    urdf = _urdf("heart", 0.256, _inertial(m, com, I), [('<mesh filename="heart.obj"/>', (0, 0, 0))], "0.9 0.2 0.3 1")
    return ObjectSpec("heart", urdf, {"heart.obj": _prism_obj(outline, h)}, m, 0.0458, 0.100, 0.256, h,
                      float(np.ptp(outline[:, 0])), near)


def flashlight() -> ObjectSpec:
    """Flashlight standing on its lens end: a round base of radius 0.028 m (a 48-gon, a vertex
    towards the robot), 0.19 m tall. Its footprint is curved, so it tips about one point of its
    rim and nothing but friction at that point holds its yaw. pybullet collides the convex hull
    of a mesh, so the lens recess is not modelled; a fillet on the rim is left out too: it
    would roll the pivot outwards by (radius x tilt) and the paper's x_c = 0.028 m is the rim's
    radius. m 0.387 kg; CoM on the axis 0.0938 m up."""
    m, r, h = 0.387, 0.028, 0.19
    I = (m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2)
    urdf = _urdf("flashlight", 0.240, _inertial(m, (0, 0, 0.0938), I),
                 [('<mesh filename="flashlight.obj"/>', (0, 0, 0))], "0.15 0.15 0.15 1")
    return ObjectSpec("flashlight", urdf, {"flashlight.obj": _revolved_obj([(r, 0.0), (r, h)])}, m, 0.028, 0.0938,
                      0.240, h, 2 * r, r)


def monitor() -> ObjectSpec:
    """Computer monitor, 0.53 m tall: base plate 0.20 x 0.25 m on rubber feet (mu 0.643), neck,
    screen. 5.04 kg; CoM 0.060 m behind the base's front edge, 0.232 m up."""
    m = 5.04
    base, neck, screen = (0.20, 0.25, 0.03), (0.04, 0.06, 0.19), (0.04, 0.55, 0.31)  # a weighted stand
    front = 0.10  # base from x = -0.10 to +0.10; front edge at +0.10
    shapes = [(f'<box size="{base[0]} {base[1]} {base[2]}"/>', (0, 0, base[2] / 2)),
              (f'<box size="{neck[0]} {neck[1]} {neck[2]}"/>', (0.02, 0, base[2] + neck[2] / 2)),
              (f'<box size="{screen[0]} {screen[1]} {screen[2]}"/>', (0.03, 0, 0.53 - screen[2] / 2))]
    I = _box_inertia(m, 0.15, 0.45, 0.45)
    urdf = _urdf("monitor", 0.643, _inertial(m, (front - 0.060, 0, 0.232), I), shapes, "0.1 0.1 0.12 1")
    return ObjectSpec("monitor", urdf, {}, m, 0.060, 0.232, 0.643, 0.53, base[0], front)


PAPER = {"box": box, "heart": heart, "flashlight": flashlight, "monitor": monitor}


def load_spec(name_or_path: str) -> ObjectSpec:
    """A paper object by name, or a single-body URDF whose <inertial> gives m and the CoM and
    whose <contact><lateral_friction> gives mu_t; its near edge is its collision footprint's
    +x extent. Collision shapes: box, cylinder, sphere, or a mesh file (read with trimesh,
    relative to the URDF's directory)."""
    if name_or_path in PAPER:
        return PAPER[name_or_path]()
    if not name_or_path.endswith(".urdf"):
        raise ObjectError(f"{name_or_path}: unknown object (one of {', '.join(PAPER)}, or a path to a .urdf)")
    try:
        root = ET.parse(name_or_path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ObjectError(f"{name_or_path}: unreadable URDF ({e})") from None
    links = root.findall("link")
    if len(links) != 1 or root.findall("joint"):
        raise ObjectError(f"{name_or_path}: expected a single-body URDF (one link, no joints), found {len(links)} links")
    inertial = links[0].find("inertial")
    if inertial is None or inertial.find("mass") is None:
        raise ObjectError(f"{name_or_path}: link {links[0].get('name')!r}: no <inertial> with a <mass>")
    m = _number(name_or_path, "inertial/mass@value", inertial.find("mass").get("value"), positive=True)
    o = inertial.find("origin")
    com = _numbers(name_or_path, "inertial/origin@xyz", o.get("xyz", "0 0 0") if o is not None else "0 0 0", 3)
    fr = links[0].find("contact/lateral_friction")
    if fr is None:
        raise ObjectError(f"{name_or_path}: no <contact><lateral_friction> to give mu_t")
    mu = _number(name_or_path, "contact/lateral_friction@value", fr.get("value"), positive=True)
    xs, zs = _collision_extent(name_or_path, links[0])
    if not xs[0] < com[0] < xs[1]:
        raise ObjectError(f"{name_or_path}: the CoM (x = {com[0]:.3f} m) is outside the collision footprint "
                          f"({xs[0]:.3f}..{xs[1]:.3f} m): it would not stand")
    with open(name_or_path) as f:
        text = f.read()
    near = xs[1]
    return ObjectSpec(os.path.splitext(os.path.basename(name_or_path))[0], text, {}, m, near - com[0], com[2], mu,
                      zs[1], xs[1] - xs[0], near, source=os.path.abspath(name_or_path))


def _collision_extent(path, link) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and z extents of the link's collision shapes (each with its origin's xyz and rpy)."""
    pts = [_collision_points(path, c) for c in link.findall("collision")]
    if not pts:
        raise ObjectError(f"{path}: no <collision> geometry")
    p = np.vstack(pts)
    return (float(p[:, 0].min()), float(p[:, 0].max())), (float(p[:, 2].min()), float(p[:, 2].max()))


def _collision_points(path, c) -> np.ndarray:
    """Points whose hull is the collision shape, in the link frame, shape=(N, 3) [m]."""
    g = c.find("geometry")
    box, cyl, sph, mesh = (g.find(k) if g is not None else None for k in ("box", "cylinder", "sphere", "mesh"))
    if box is not None:
        h = _numbers(path, "collision/box@size", box.get("size"), 3, positive=True) / 2
        p = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    elif cyl is not None:
        r = _number(path, "collision/cylinder@radius", cyl.get("radius"), positive=True)
        hz = _number(path, "collision/cylinder@length", cyl.get("length"), positive=True) / 2
        a = np.linspace(0, 2 * math.pi, 64, endpoint=False)
        ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
        p = np.vstack([np.column_stack([ring, np.full(64, z)]) for z in (-hz, hz)])
    elif sph is not None:
        r = _number(path, "collision/sphere@radius", sph.get("radius"), positive=True)
        p = np.vstack([np.eye(3), -np.eye(3)]) * r  # the extents of a sphere turn with nothing
    elif mesh is not None:
        p = _mesh_vertices(path, mesh)
    else:
        raise ObjectError(f"{path}: a <collision> without a box, cylinder, sphere or mesh geometry")
    o = c.find("origin")
    xyz = _numbers(path, "collision/origin@xyz", o.get("xyz", "0 0 0") if o is not None else "0 0 0", 3)
    rpy = _numbers(path, "collision/origin@rpy", o.get("rpy", "0 0 0") if o is not None else "0 0 0", 3)
    return p @ Rotation.from_euler("xyz", rpy).as_matrix().T + xyz


def _mesh_vertices(path, mesh) -> np.ndarray:
    import trimesh
    name = mesh.get("filename")
    if not name:
        raise ObjectError(f"{path}: collision/mesh@filename: missing")
    file = os.path.join(os.path.dirname(os.path.abspath(path)), name.removeprefix("file://"))
    if name.startswith("package://"):
        raise ObjectError(f"{path}: collision/mesh@filename: {name}: package:// paths are not resolved; "
                          f"give the mesh relative to the URDF")
    try:
        m = trimesh.load(file, force="mesh")
    except (OSError, ValueError) as e:
        raise ObjectError(f"{path}: collision/mesh {name}: unreadable ({e})") from None
    if len(m.vertices) < 4:
        raise ObjectError(f"{path}: collision/mesh {name}: no solid in it ({len(m.vertices)} vertices)")
    scale = mesh.get("scale")
    s = _numbers(path, "collision/mesh@scale", scale, 3, positive=True) if scale else np.ones(3)
    return np.asarray(m.vertices) * s


def _number(path: str, field: str, text, positive: bool = False) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ObjectError(f"{path}: {field}: expected a number, got {text!r}") from None
    if not np.isfinite(v) or (positive and v <= 0):
        raise ObjectError(f"{path}: {field}: expected a {'positive ' if positive else ''}finite number, got {text!r}")
    return v


def _numbers(path: str, field: str, text, n: int, positive: bool = False) -> np.ndarray:
    parts = (text or "").split()
    if len(parts) != n:
        raise ObjectError(f"{path}: {field}: expected {n} numbers, got {text!r}")
    return np.array([_number(path, field, p, positive) for p in parts])
