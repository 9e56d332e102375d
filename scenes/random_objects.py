"""Objects nobody tuned for: single-body box URDFs with the CoM anywhere inside, and the eight
random boxes of issue 21 as data.

A box is W (along the tipping direction, x_P) x D (along the edge) x H, its frame {P} at the
footprint's centre on the table (as the paper objects'), the near edge at x_P = +W/2, the CoM
x_c in from it and z_c up, at y = 0; the inertia a uniform box's about the CoM. The session
places it with its near edge at x = 0.40 m at yaw 0 when the pose's x is 0.40 + W/2.
"""
from __future__ import annotations

from dataclasses import dataclass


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
    import os
    ap = argparse.ArgumentParser(prog="python -m scenes.random_objects", description=main.__doc__)
    ap.add_argument("out", help="directory for the URDFs (created)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    for c in ISSUE21:
        path = os.path.join(a.out, f"{c.name}.urdf")
        with open(path, "w") as f:
            f.write(c.urdf())
        print(f"python -m fgtip.session --object {path} --pose {c.pose_arg()} --seed {c.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
