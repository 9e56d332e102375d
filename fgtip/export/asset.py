"""A measured object as one rigid body a simulator can load: the mesh from the session's clouds in
the object's frame {P}, the posterior's mass and CoM, the inertia at uniform density, mu_t.

{P} (docs/export.md): origin on the table at the centroid of the footprint outline, z_P up,
x_P horizontal from the footprint over the near edge (the one fgtip tipped first, facing the
robot), y_P = z_P x x_P. The near edge is the line x_P = e_near; the CoM is (e_near - x_c, 0, z_c):
y_c = 0 is vision's footprint centroid (press-and-pull does not measure it). This is the
convention of scenes/objects.py, so the URDF loads through scenes' user-URDF path as itself."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from core.errors import FgtipError
from core.models.rigid_body import physical_violations, prism, uniform_inertia_about

INERTIA_NOTE = ("inertia: the mesh at uniform density and the estimated mass, shifted to the estimated CoM "
                "(parallel axis); fgtip measures m and the CoM, not the mass distribution")
GEOMETRY_NOTE = ("mesh: the perceived footprint's convex hull, fitted along x to the measured near edge and width, "
                 "extruded to the perceived top height")


class ExportError(FgtipError):
    """A run or a value that cannot become a loadable asset: one line naming it."""


@dataclass(frozen=True)
class Geometry:
    mesh: object  # trimesh.Trimesh, watertight, in {P} [m]
    e_near: float  # the near edge's x_P [m]
    top_height: float  # [m]
    width: float  # [m] along x_P: the near edge to the far one (perception's, else the outline's)
    outline: np.ndarray  # shape=(K, 2) the footprint in {P} [m], convex, counter-clockwise
    base_T_object: np.ndarray  # shape=(4, 4) where {P} was in {B} when the clouds were taken


@dataclass(frozen=True)
class Values:
    """One body's parameters: the posterior mean, or one draw from it."""
    m: float  # [kg]
    x_c: float  # [m] horizontal from the near edge into the footprint
    z_c: float  # [m] above the table
    mu_t: float  # object-table friction coefficient

    def as_dict(self) -> dict:
        return {"m": self.m, "x_c": self.x_c, "z_c": self.z_c, "mu_t": self.mu_t}


@dataclass(frozen=True)
class Body:
    """What every format writes."""
    name: str
    values: Values
    com: np.ndarray  # shape=(3,) in {P} [m]
    inertia: np.ndarray  # shape=(3, 3) about the CoM, {P}'s axes [kg m^2]
    note: str  # the assumptions, written into each file

    @property
    def mass(self) -> float:
        return self.values.m


def geometry_from_clouds(path: str):
    """The object's mesh and frame from a session's perception_clouds.npz, perceived again with
    fgtip.perception's defaults (as the session did)."""
    from fgtip.perception.clouds_file import load_clouds
    from fgtip.perception.pipeline import perceive
    if not os.path.isfile(path):
        raise ExportError(f"{path}: missing; the mesh is built from the session's depth clouds")
    p = perceive(load_clouds(path))
    x = np.array([p.x_O[0], p.x_O[1], 0.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    hull = np.asarray(p.footprint_hull, float)
    if len(hull) < 3:
        raise ExportError(f"{path}: perception found no footprint outline")
    c = _polygon_centroid(hull[:, :2])
    origin = np.array([c[0], c[1], float(np.mean(hull[:, 2]))])
    outline = ((hull - origin) @ R)[:, :2]
    e_near = float((np.asarray(p.pivot_point, float) - origin) @ x)
    outline = fit_to_edges(outline, e_near, p.width)
    shift = _polygon_centroid(outline)  # {P}'s origin: the fitted outline's centroid
    outline, e_near = outline - shift, e_near - float(shift[0])
    origin = origin + R[:, :2] @ shift
    try:
        mesh = prism(outline, p.top_height)
    except ValueError as e:
        raise ExportError(f"{path}: {e}") from None
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, origin
    width = float(p.width) if p.width else float(e_near - outline[:, 0].min())
    return Geometry(mesh, e_near, float(p.top_height), width, outline, T)


PYBULLET_MARGIN_M = 1e-3  # pybullet pads every URDF mesh's collision shape by this (its URDF importer)


def pybullet_collision_mesh(g: Geometry):
    """The collision mesh for pybullet: the prism with its top 2 margins lower. Resting on its padded
    base the body stands one margin up, so its padded top is at the measured height (where a
    recorded fingertip pressed), while each edge's rounding is centred on the measured edge, about
    which it still tips at atan2(x_c, z_c)."""
    return prism(g.outline, g.top_height - 2 * PYBULLET_MARGIN_M)


EDGE_MARGIN_M = 3e-3  # the hull is stretched this far past each measured edge
SHOULDER_M = 5e-3  # and cut this far inside it, the cut moved out onto the edge


def fit_to_edges(outline_xy: np.ndarray, e_near: float, width: float | None) -> np.ndarray:
    """The outline with its near and far sides straight on the edges the estimate was measured
    about (the pivot line x = e_near and, with a width, x = e_near - width), which a simulator
    tips it about. The perceived hull's own x extent carries the depth noise of its wall points
    (4 mm past the pivot line on the box) and its corners are rounded by it, so it is stretched
    EDGE_MARGIN_M past each edge, cut SHOULDER_M inside it, and the cut moved out onto the edge.
    A straight edge matters to both simulators: tipped about one vertex of a rounded polygon a body
    rolls sideways onto a chord inside it (the flashlight tipped at 12 deg for a theta* of 16.5 in
    pybullet), and MuJoCo's plane-mesh contact, given a rounded corner beside an edge's end, took
    the corner for the end and the body stood on one point. Without a width only the near side is
    moved."""
    o = _ordered(np.asarray(outline_xy, float))
    lo, hi = o[:, 0].min(), o[:, 0].max()
    d = EDGE_MARGIN_M
    far = e_near - width if width else lo + (e_near - hi)
    o[:, 0] = far - d + (o[:, 0] - lo) * (e_near - far + 2 * d) / (hi - lo)
    o = _clip_x(o, far + SHOULDER_M, e_near - SHOULDER_M)
    o[np.isclose(o[:, 0], e_near - SHOULDER_M, atol=1e-12), 0] = e_near
    o[np.isclose(o[:, 0], far + SHOULDER_M, atol=1e-12), 0] = far
    return _ordered(o)


def _ordered(xy: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull
    return xy[ConvexHull(xy).vertices]


def _clip_x(poly: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """A convex polygon (ordered) cut to lo <= x <= hi: Sutherland-Hodgman against the two lines
    (no polygon library among the dependencies; a few lines of it)."""
    for inside, x0 in ((lambda p: p[0] <= hi, hi), (lambda p: p[0] >= lo, lo)):
        out = []
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            if inside(a):
                out.append(a)
            if inside(a) != inside(b):
                t = (x0 - a[0]) / (b[0] - a[0])
                out.append(a + t * (b - a))
        poly = np.array(out)
    return poly


def _polygon_centroid(xy: np.ndarray) -> np.ndarray:
    """Area centroid of the convex hull of xy (shape=(K, 2)), by the shoelace formula over
    scipy's hull vertices (counter-clockwise)."""
    x, y = _ordered(xy).T
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2
    if abs(a) < 1e-12:
        return xy.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * a)


def body(name: str, v: Values, g: Geometry, inertia: np.ndarray | None = None, source: str = "") -> Body:
    """The body of v on g, checked loadable; inertia: a given tensor about the CoM (else the
    uniform-density one). ExportError naming the violated condition."""
    com = np.array([g.e_near - v.x_c, 0.0, v.z_c])
    if not (np.isfinite(v.m) and v.m > 0):
        raise ExportError(f"{name}: mass {v.m} kg is not > 0")
    if not (np.isfinite(v.mu_t) and v.mu_t > 0):
        raise ExportError(f"{name}: mu_t {v.mu_t} is not > 0")
    I = uniform_inertia_about(g.mesh, v.m, com) if inertia is None else np.asarray(inertia, float)
    bad = physical_violations(v.m, I, com, g.mesh)
    if bad:
        raise ExportError(f"{name}: not loadable: {bad[0]}")
    how = INERTIA_NOTE if inertia is None else "inertia: given on the command line, about the CoM"
    note = (f"fgtip export{(' of ' + source) if source else ''}. Frame {{P}}: origin on the table at the footprint "
            f"outline's centroid, z up, x towards the near edge (x = {g.e_near:.4f} m). m {v.m:.5f} kg, "
            f"CoM ({com[0]:.4f}, {com[1]:.4f}, {com[2]:.4f}) m (y_c = the footprint centroid: not measured), "
            f"mu_t {v.mu_t:.4f} against a table of friction 1. {how}. {GEOMETRY_NOTE}.")
    return Body(name, v, com, I, note)


def read_report(run_dir: str) -> dict:
    path = os.path.join(run_dir, "report.json")
    if not os.path.isfile(path):
        raise ExportError(f"{path}: missing; export needs a session's (or fgtip.estimate's) report")
    try:
        with open(path) as f:
            rep = json.load(f)
    except (OSError, ValueError) as e:
        raise ExportError(f"{path}: unreadable ({e})") from None
    if not isinstance(rep, dict) or not isinstance(rep.get("estimates"), dict):
        raise ExportError(f"{path}: estimates: missing; not an fgtip report")
    return rep


def posterior_of(rep: dict, path: str, mu_t: float | None = None,
                 need_cov: bool = True) -> tuple[Values, np.ndarray, list[str]]:
    """(the posterior mean, its covariance, the covariance's names among m, x_c, z_c, mu_t) from a
    report; ExportError when m is not identified or a value is missing or malformed. Without
    need_cov (no draws asked for) a missing covariance is an empty one."""
    est = rep["estimates"]

    def mean(k):
        e = est.get(k)
        if e is None:
            return None
        if not isinstance(e, dict):
            raise ExportError(f"{path}: estimates.{k}: expected an object with a mean, got {type(e).__name__}")
        v = e.get("mean")
        if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)):
            raise ExportError(f"{path}: estimates.{k}.mean: expected a finite number, got {v!r}")
        return v
    if mean("m") is None or (est.get("m") or {}).get("identified") is False:
        raise ExportError(f"{path}: estimates.m: not identified (one pivot and no x_c): an asset needs a mass; "
                          "give the session --x-c, or tip over both edges")
    for k in ("x_c", "z_c"):
        if mean(k) is None:
            raise ExportError(f"{path}: estimates.{k}: missing")
    mu = mu_t if mu_t is not None else mean("mu_t")
    if mu is None:
        raise ExportError(f"{path}: estimates.mu_t: not estimated (no Mode 1 push); give --mu-t")
    v = Values(float(mean("m")), float(mean("x_c")), float(mean("z_c")), float(mu))
    cov = rep.get("covariance")
    if not need_cov and not cov:
        return v, np.zeros((0, 0)), []
    try:
        names = list(cov.get("names") or [])
        want = [n for n in ("m", "x_c", "z_c", "mu_t") if n in names and not (n == "mu_t" and mu_t is not None)]
        C = np.asarray(cov["matrix"], float)
        idx = [names.index(n) for n in want]
        C = C[np.ix_(idx, idx)]
    except (AttributeError, KeyError, ValueError, TypeError, IndexError):
        raise ExportError(f"{path}: covariance: missing or malformed; the draws need it") from None
    if not want or not np.all(np.isfinite(C)) or not np.allclose(C, C.T) or np.linalg.eigvalsh(C).min() < -1e-12:
        raise ExportError(f"{path}: covariance: not a finite symmetric positive semi-definite matrix over "
                          f"{', '.join(want) or 'm, x_c, z_c, mu_t'}; the draws need it")
    return v, C, want
