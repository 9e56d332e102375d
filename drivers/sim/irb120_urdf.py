"""The IRB120 as a URDF with primitive shapes, generated from core.models.irb120 so the sim arm
and the kinematics that plan and check its motions cannot disagree.

Every link has an inertial (pybullet gives links without one 1 kg, and the wrist sensor would
read ~20 N at rest). The wrist F/T sensor is a fixed joint between the flange and the sensor
body; behind it a rigid finger carries the tool point (the rigid link "tool_point", what the
robot's kinematics report) and, on three spring joints (the pad), the sphere that touches (the
fingertip)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.models.irb120 import JOINTS, LINK_MASSES


@dataclass(frozen=True)
class ToolGeometry:
    sensor_thickness: float = 0.0333  # [m] ATI Net F/T Gamma body along the flange x axis
    sensor_radius: float = 0.0378
    sensor_mass: float = 0.255
    finger_length: float = 0.100  # [m] from the sensor face to the fingertip centre
    finger_radius: float = 0.008
    finger_mass: float = 0.05
    tip_radius: float = 0.010
    tip_mass: float = 0.03
    # The fingertip pad's compliance: the sphere hangs on three orthogonal spring joints,
    # equally stiff, so a load deflects it along the load. A rigid tip clamps an object between
    # the position-driven arm and the table, and Bullet then loads the finger's static friction
    # to its cone on the arm's micro-drift (a monitor push pressed it down with 0.9 x the push
    # force); compliance only across the finger made the tip slide down the face under the push.
    pad_stiffness: float = 1e4  # [N/m] per axis
    pad_damping: float = 25.0  # [N s/m], ~0.7 of critical for the tip's mass
    pad_travel: float = 0.008  # [m] the pad's end stops
    # The tip's contact, in series with the pad (per contact point: Bullet's manifold can hold
    # several, each as stiff). At 2e4 a 2.5 kg box's 30 N press sank the ball 1.4 mm, then a second
    # manifold point halved that mid-arc (z_c -9 %); at 1e5 light boxes' z_c went 3-4 % high
    # (docs/decisions/sim-ft-from-pad-springs.md). 4e4 holds one point through the arcs of both.
    tip_contact_stiffness: float = 4e4  # [N/m]
    tip_contact_damping: float = 280.0  # [N s/m]: 200 at 2e4, scaled by sqrt(stiffness)

    def flange_T_sensor(self) -> np.ndarray:
        """The F/T frame {S} at the sensor's tool face, axes as the flange's."""
        T = np.eye(4)
        T[0, 3] = self.sensor_thickness
        return T

    def flange_T_tip(self) -> np.ndarray:
        T = np.eye(4)
        T[0, 3] = self.sensor_thickness + self.finger_length
        return T


# Link shapes: (shape, size, centre in the link frame, rpy) - enough volume for the cameras and
# collision checks, not a CAD model.
_SHAPES = (
    ("cylinder", (0.09, 0.20), (0.0, 0.0, 0.10), (0, 0, 0)),          # base
    ("cylinder", (0.07, 0.18), (0.0, 0.0, 0.16), (0, 0, 0)),          # link 1
    ("box", (0.08, 0.10, 0.30), (0.0, 0.0, 0.135), (0, 0, 0)),        # link 2 (upper arm)
    ("box", (0.10, 0.10, 0.12), (0.0, 0.0, 0.035), (0, 0, 0)),        # link 3 (elbow)
    ("cylinder", (0.045, 0.26), (0.15, 0.0, 0.0), (0, 1.5708, 0)),    # link 4 (forearm)
    ("cylinder", (0.035, 0.08), (0.0, 0.0, 0.0), (1.5708, 0, 0)),     # link 5 (wrist)
    ("cylinder", (0.03, 0.012), (0.066, 0.0, 0.0), (0, 1.5708, 0)),   # link 6 (flange)
)


def _geometry(shape, size) -> str:
    if shape == "cylinder":
        return f'<cylinder radius="{size[0]}" length="{size[1]}"/>'
    if shape == "sphere":
        return f'<sphere radius="{size[0]}"/>'
    return f'<box size="{size[0]} {size[1]} {size[2]}"/>'


def _inertia(shape, size, m) -> tuple[float, float, float]:
    """Principal inertias of a solid primitive about its centre, in its own axes."""
    if shape == "cylinder":
        r, h = size
        return (m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2)
    if shape == "sphere":
        i = 0.4 * m * size[0] ** 2
        return (i, i, i)
    a, b, c = size
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _link(name, shape, size, xyz, rpy, mass, rgba="0.9 0.45 0.1 1", contact="", inertial_xyz=None) -> str:
    # The inertial frame keeps the link's axes (the shape's inertia is rotated into them):
    # pybullet reports joint reaction wrenches in the child's inertial frame, so {S} stays the
    # ft_sensor link frame.
    R = Rotation.from_euler("xyz", rpy).as_matrix()
    I = R @ np.diag(_inertia(shape, size, mass)) @ R.T
    g = _geometry(shape, size)
    o = f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
    c = xyz if inertial_xyz is None else inertial_xyz
    oi = f'<origin xyz="{c[0]} {c[1]} {c[2]}" rpy="0 0 0"/>'
    return (f'  <link name="{name}">\n    {contact}<inertial>{oi}<mass value="{mass}"/>'
            f'<inertia ixx="{I[0, 0]:.6g}" iyy="{I[1, 1]:.6g}" izz="{I[2, 2]:.6g}" ixy="{I[0, 1]:.6g}" '
            f'ixz="{I[0, 2]:.6g}" iyz="{I[1, 2]:.6g}"/></inertial>\n'
            f'    <visual>{o}<geometry>{g}</geometry><material name="{name}_m"><color rgba="{rgba}"/></material></visual>\n'
            f'    <collision>{o}<geometry>{g}</geometry></collision>\n  </link>\n')


def irb120_urdf(tool: ToolGeometry = ToolGeometry(), tip_friction: float = 6.0) -> str:
    """URDF text. Links: base_link, link_1..link_6 (link_6 = flange frame), ft_sensor ({S} at its
    tool face), finger, fingertip (frame at the sphere centre: the tool point)."""
    names = ["base_link"] + [f"link_{i}" for i in range(1, 7)]
    out = ['<?xml version="1.0"?>\n<robot name="irb120">\n']
    for name, (shape, size, xyz, rpy), mass in zip(names, _SHAPES, LINK_MASSES):
        out.append(_link(name, shape, size, xyz, rpy, mass))
    for parent, child, j in zip(names[:-1], names[1:], JOINTS):
        out.append(f'  <joint name="{j.name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                   f'<origin xyz="{j.origin[0]} {j.origin[1]} {j.origin[2]}" rpy="0 0 0"/>'
                   f'<axis xyz="{j.axis[0]} {j.axis[1]} {j.axis[2]}"/>'
                   f'<limit lower="{j.lower:.6f}" upper="{j.upper:.6f}" effort="100" velocity="4.4"/></joint>\n')
    t = tool
    # Its inertial sits at the {S} origin: the sensor body's weight acts there.
    out.append(_link("ft_sensor", "cylinder", (t.sensor_radius, t.sensor_thickness),
                     (-t.sensor_thickness / 2, 0, 0), (0, 1.5708, 0), t.sensor_mass, "0.6 0.6 0.6 1",
                     inertial_xyz=(0, 0, 0)))
    out.append('  <joint name="ft_joint" type="fixed"><parent link="link_6"/><child link="ft_sensor"/>'
               f'<origin xyz="{t.sensor_thickness} 0 0" rpy="0 0 0"/></joint>\n')
    finger_len = t.finger_length - t.tip_radius
    out.append(_link("finger", "cylinder", (t.finger_radius, finger_len), (finger_len / 2, 0, 0),
                     (0, 1.5708, 0), t.finger_mass, "0.2 0.2 0.2 1"))
    out.append('  <joint name="finger_joint" type="fixed"><parent link="ft_sensor"/><child link="finger"/>'
               '<origin xyz="0 0 0" rpy="0 0 0"/></joint>\n')
    contact = (f'<contact><lateral_friction value="{tip_friction}"/><friction_anchor/>'
               f'<stiffness value="{t.tip_contact_stiffness:g}"/><damping value="{t.tip_contact_damping:g}"/></contact>\n    ')
    out.append(_link("tool_point", "sphere", (0.001,), (0, 0, 0), (0, 0, 0), 1e-3, "0.1 0.1 0.1 1"))
    out.append('  <joint name="tool_joint" type="fixed"><parent link="finger"/><child link="tool_point"/>'
               f'<origin xyz="{t.finger_length} 0 0" rpy="0 0 0"/></joint>\n')
    lim = f'<limit lower="{-t.pad_travel}" upper="{t.pad_travel}" effort="200" velocity="1"/>'
    chain = (("tool_point", "pad_x", "1 0 0"), ("pad_x", "pad_y", "0 1 0"), ("pad_y", "fingertip", "0 0 1"))
    for parent, child, axis in chain:
        if child != "fingertip":
            out.append(_link(child, "sphere", (0.001,), (0, 0, 0), (0, 0, 0), 0.005, "0.1 0.1 0.1 1"))
        else:
            out.append(_link(child, "sphere", (t.tip_radius,), (0, 0, 0), (0, 0, 0), t.tip_mass, "0.1 0.1 0.1 1", contact))
        out.append(f'  <joint name="{child}_spring" type="prismatic"><parent link="{parent}"/><child link="{child}"/>'
                   f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>{lim}</joint>\n')
    out.append("</robot>\n")
    return "".join(out)
