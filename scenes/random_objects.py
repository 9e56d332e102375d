"""Objects nobody tuned for: single-body URDFs (boxes, and prisms over a convex hexagon as an
OBJ mesh) with the CoM anywhere inside, the eight random boxes of issue 21 as data, and a seeded
draw of more (`draw`) for `python -m fgtip.bench random`.

An object is W (along the tipping direction, x_P) x D (along the edge) x H, its frame {P} at the
footprint's bounding-box centre on the table (as the paper objects'), the near edge at
x_P = +W/2, the CoM x_c in from it and z_c up, at y = 0. The inertia is the shape's at uniform
density about its own centroid, carried to the CoM unchanged (any such tensor is physical). The
session places it with its near edge at x = 0.40 m at yaw 0 when the pose's x is 0.40 + W/2.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from drivers.sim.world import WorldSettings


@dataclass(frozen=True)
class BoxCase:
    """One box and where it stands."""

    name: str
    W: float  # [m] along the tipping direction, 0.08-0.16 in issue 21
    D: float  # [m] along the edge, 0.06-0.17
    H: float  # [m] 0.12-0.34
    m: float  # [kg] 0.2-2.6
    x_c: float  # [m] the CoM from the near edge, in (0, W)
    z_c: float  # [m] the CoM's height, in (0, H)
    mu_t: float  # table friction (the URDF's lateral_friction; the cell's table has 1)
    pose: tuple[float, float, float]  # {P} in {B}: x, y [m], yaw [rad]
    seed: int  # the session's --seed

    def urdf(self) -> str:
        """The URDF text: box collision and visual, <contact> with mu_t, rolling 0, spinning 0.001."""
        if not (0 < self.x_c < self.W and 0 < self.z_c < self.H):
            raise ValueError(f"{self.name}: the CoM (x_c {self.x_c}, z_c {self.z_c}) is outside the box")
        W, D, H, m = self.W, self.D, self.H, self.m
        ixx, iyy, izz = m * (D * D + H * H) / 12, m * (W * W + H * H) / 12, m * (W * W + D * D) / 12
        return (f'<?xml version="1.0"?><robot name="{self.name}"><link name="body">'
                f'<contact><lateral_friction value="{self.mu_t}"/><rolling_friction value="0"/>'
                f'<spinning_friction value="0.001"/></contact>'
                f'<inertial><origin xyz="{W / 2 - self.x_c:.6f} 0 {self.z_c:.6f}"/><mass value="{m}"/>'
                f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>'
                f'<visual><origin xyz="0 0 {H / 2}"/><geometry><box size="{W} {D} {H}"/></geometry></visual>'
                f'<collision><origin xyz="0 0 {H / 2}"/><geometry><box size="{W} {D} {H}"/></geometry></collision>'
                f'</link></robot>')

    def pose_arg(self) -> str:
        """The session's --pose X,Y,YAW."""
        return ",".join(f"{v:g}" for v in self.pose)

    def truth(self) -> dict:
        return {"m": self.m, "x_c": self.x_c, "z_c": self.z_c, "mu_t": self.mu_t}

    def write(self, out: str) -> str:
        """The URDF in out; returns its path."""
        path = os.path.join(out, f"{self.name}.urdf")
        with open(path, "w") as f:
            f.write(self.urdf())
        return path


@dataclass(frozen=True)
class PrismCase(BoxCase):
    """A vertical prism over a convex hexagon symmetric about y_P, as an OBJ collision and visual
    mesh: the near edge a straight side of length near_frac D at x_P = +W/2, the far side one of
    far_frac D at -W/2, the full depth D at x_P = x_mid (the two side vertices)."""

    near_frac: float = 1.0  # (0, 1]
    far_frac: float = 1.0  # (0, 1]
    x_mid: float = 0.0  # [m] in (-W/2, W/2)

    def outline(self) -> np.ndarray:
        """The hexagon, counter-clockwise from the near edge's -y end, shape=(6, 2) [m]."""
        W, D = self.W, self.D
        return np.array([[W / 2, -self.near_frac * D / 2], [W / 2, self.near_frac * D / 2], [self.x_mid, D / 2],
                         [-W / 2, self.far_frac * D / 2], [-W / 2, -self.far_frac * D / 2], [self.x_mid, -D / 2]])

    def mesh(self):
        """The prism as a trimesh.Trimesh (watertight, outward normals)."""
        import trimesh
        o = self.outline()
        n = len(o)
        v = np.vstack([np.column_stack([o, np.zeros(n)]), np.column_stack([o, np.full(n, self.H)])])
        fan = [[0, k + 1, k] for k in range(1, n - 1)]  # the bottom, seen from below; convex: a fan
        sides = [f for k in range(n) for f in ([k, (k + 1) % n, n + (k + 1) % n], [k, n + (k + 1) % n, n + k])]
        mesh = trimesh.Trimesh(v, fan + [[n + a, n + c, n + b] for a, b, c in fan] + sides, process=True)
        if not (mesh.is_watertight and mesh.volume > 0):
            raise ValueError(f"{self.name}: the prism's mesh is not a closed outward solid")
        return mesh

    def urdf(self, mesh_file: str | None = None) -> str:
        if not (0 < self.x_c < self.W and 0 < self.z_c < self.H):
            raise ValueError(f"{self.name}: the CoM (x_c {self.x_c}, z_c {self.z_c}) is outside the prism")
        mesh_file = mesh_file or f"{self.name}.obj"
        mesh = self.mesh()
        I = self.m * mesh.moment_inertia / mesh.volume  # uniform density, about its centroid, in {P}'s axes
        geom = f'<geometry><mesh filename="{mesh_file}"/></geometry>'
        return (f'<?xml version="1.0"?><robot name="{self.name}"><link name="body">'
                f'<contact><lateral_friction value="{self.mu_t}"/><rolling_friction value="0"/>'
                f'<spinning_friction value="0.001"/></contact>'
                f'<inertial><origin xyz="{self.W / 2 - self.x_c:.6f} 0 {self.z_c:.6f}"/><mass value="{self.m}"/>'
                f'<inertia ixx="{I[0, 0]:.6g}" iyy="{I[1, 1]:.6g}" izz="{I[2, 2]:.6g}" ixy="{I[0, 1]:.6g}" '
                f'ixz="{I[0, 2]:.6g}" iyz="{I[1, 2]:.6g}"/></inertial>'
                f'<visual>{geom}</visual><collision>{geom}</collision></link></robot>')

    def write(self, out: str) -> str:
        """The URDF and its OBJ in out; returns the URDF's path."""
        self.mesh().export(os.path.join(out, f"{self.name}.obj"))
        return super().write(out)


@dataclass(frozen=True)
class Ranges:
    """What `draw` draws from, uniformly: issue 21's ranges (its eight boxes lie inside them)."""

    W: tuple = (0.08, 0.16)  # [m]
    D: tuple = (0.06, 0.17)  # [m]
    H: tuple = (0.12, 0.34)  # [m]
    m: tuple = (0.2, 2.6)  # [kg]
    x_c_frac: tuple = (0.3, 0.7)  # x_c / W
    z_c_frac: tuple = (0.25, 0.6)  # z_c / H
    mu_t: tuple = (0.17, 0.57)
    y: tuple = (-0.04, 0.04)  # [m] {P}'s y in {B}; x is 0.40 + W/2 (the near edge at 0.40 m)
    yaw: tuple = (-0.3, 0.3)  # [rad]
    prism_share: float = 0.5  # of the objects drawn
    near_frac: tuple = (0.6, 1.0)  # prism sides, fractions of D
    far_frac: tuple = (0.3, 1.0)
    x_mid_frac: tuple = (-0.25, 0.25)  # prism side vertices' x_P / W
    near_edge_x: float = 0.40  # [m]
    # The press-and-pull's envelope in this cell: either edge must tip before the table slides
    # or the finger slips with a press of at most envelope_press_N (planner.press_model at the
    # object's truth, pressed envelope_press_a_m in from the edge with the cell's finger
    # friction). The planner presses up to 30 N but plans on a belief, not the truth: in issue
    # 21's first 24-object run none needing 22.5 N or less was refused for want of press and
    # every one needing 26 N or more was ("no press within the limits tips the object").
    # Objects outside are drawn and set aside, not run (`draw`'s rejected).
    envelope_press_N: float = 20.0
    envelope_press_a_m: float = 0.012
    finger_mu: float = WorldSettings().finger_friction  # the cell's finger-object friction


def press_to_tip(case: BoxCase, ranges: Ranges = Ranges()) -> tuple[float, float]:
    """The least press [N] that tips the object about its near and its far edge before the table
    slides or the finger slips (inf: none), pressed ranges.envelope_press_a_m in from the edge."""
    from planner.press_model import press_needed
    return tuple(float(press_needed(case.m, x_arm, case.mu_t, ranges.finger_mu, case.H, ranges.envelope_press_a_m))
                 for x_arm in (case.x_c, case.W - case.x_c))


def draw(n: int, seed: int, ranges: Ranges = Ranges(), rejected: list | None = None) -> list[BoxCase]:
    """n objects from `ranges` inside its press envelope, reproducible from seed: draw i is named
    rand{seed}_{i:02d} and runs its session with --seed 1000 seed + i. Draws outside the envelope
    are skipped (their numbers left out) and appended to rejected when given."""
    rng = np.random.default_rng(seed)
    u = lambda r: float(rng.uniform(*r))  # noqa: E731
    out = []
    i = 0
    while len(out) < n:
        W, D, H = u(ranges.W), u(ranges.D), u(ranges.H)
        base = dict(name=f"rand{seed}_{i:02d}", W=round(W, 4), D=round(D, 4), H=round(H, 4), m=round(u(ranges.m), 3),
                    x_c=round(u(ranges.x_c_frac) * W, 4), z_c=round(u(ranges.z_c_frac) * H, 4),
                    mu_t=round(u(ranges.mu_t), 3),
                    pose=(round(ranges.near_edge_x + W / 2, 4), round(u(ranges.y), 4), round(u(ranges.yaw), 3)),
                    seed=1000 * seed + i)
        if rng.uniform() < ranges.prism_share:
            case = PrismCase(**base, near_frac=round(u(ranges.near_frac), 3), far_frac=round(u(ranges.far_frac), 3),
                             x_mid=round(u(ranges.x_mid_frac) * W, 4))
        else:
            case = BoxCase(**base)
        i += 1
        if max(press_to_tip(case, ranges)) <= ranges.envelope_press_N:
            out.append(case)
        elif rejected is not None:
            rejected.append(case)
    return out


# Issue 21's table: W x D x H [m], m [kg], x_c, z_c [m], mu_t, --pose, --seed.
ISSUE21 = tuple(BoxCase(*row) for row in (
    ("r0", 0.124, 0.066, 0.337, 0.930, 0.0551, 0.1445, 0.243, (0.462, -0.030, 0.292), 0),
    ("r1", 0.095, 0.169, 0.127, 0.222, 0.0648, 0.0693, 0.231, (0.447, 0.038, 0.044), 1),
    ("r2", 0.089, 0.128, 0.337, 0.265, 0.0324, 0.1480, 0.197, (0.444, 0.039, -0.067), 2),
    ("r3", 0.086, 0.140, 0.127, 0.779, 0.0376, 0.0636, 0.339, (0.443, 0.003, 0.217), 3),
    ("r4", 0.158, 0.154, 0.235, 0.961, 0.1052, 0.0836, 0.193, (0.479, 0.010, -0.154), 4),
    ("r5", 0.105, 0.104, 0.278, 0.309, 0.0687, 0.1022, 0.308, (0.452, -0.018, 0.198), 5),
    ("r6", 0.151, 0.110, 0.159, 2.533, 0.0803, 0.0806, 0.568, (0.475, 0.038, 0.298), 6),
    ("r7", 0.153, 0.112, 0.285, 1.394, 0.0645, 0.0968, 0.179, (0.477, -0.001, -0.249), 7),
))


def main(argv=None) -> int:
    """python -m scenes.random_objects DIR: write issue 21's boxes there and print their sessions."""
    import argparse
    ap = argparse.ArgumentParser(prog="python -m scenes.random_objects", description=main.__doc__)
    ap.add_argument("out", help="directory for the URDFs (created)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    for c in ISSUE21:
        path = c.write(a.out)
        print(f"python -m fgtip.session --object {path} --pose {c.pose_arg()} --seed {c.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
