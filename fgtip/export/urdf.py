"""The body as a URDF for pybullet (and any URDF reader): one link, the inertial at the CoM, the
mesh as visual and collision, mu_t in pybullet's <contact> extension.

pybullet multiplies the two bodies' lateral frictions, so this object on a table of friction 1
slides at mu_t."""
from __future__ import annotations

import xml.etree.ElementTree as ET

from fgtip.export.asset import Body

FRICTION_NOTE = (" Friction: pybullet multiplies the two bodies' lateral frictions; on a table of 1 the contact's is mu_t."
                 " Collision: pybullet pads a mesh by 1 mm, so the collision mesh's top is 2 mm lower than the visual's: "
                 "resting 1 mm up on its padded base, its padded top is at the measured height.")


def urdf_text(b: Body, mesh_file: str, collision_file: str | None = None) -> str:
    """mesh_file: the (visual) mesh's path relative to the URDF; collision_file the collision
    mesh's (fgtip.export.asset.pybullet_collision_mesh), else the visual one."""
    robot = ET.Element("robot", name=b.name)
    link = ET.SubElement(robot, "link", name=b.name)
    contact = ET.SubElement(link, "contact")
    ET.SubElement(contact, "lateral_friction", value=f"{b.values.mu_t:.6g}")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(f"{c:.6g}" for c in b.com), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{b.mass:.6g}")
    I = b.inertia
    ET.SubElement(inertial, "inertia", ixx=f"{I[0, 0]:.6g}", ixy=f"{I[0, 1]:.6g}", ixz=f"{I[0, 2]:.6g}",
                  iyy=f"{I[1, 1]:.6g}", iyz=f"{I[1, 2]:.6g}", izz=f"{I[2, 2]:.6g}")
    for kind in ("visual", "collision"):
        el = ET.SubElement(link, kind)
        ET.SubElement(el, "origin", xyz="0 0 0", rpy="0 0 0")
        name = mesh_file if kind == "visual" else collision_file or mesh_file
        ET.SubElement(ET.SubElement(el, "geometry"), "mesh", filename=name)
        if kind == "visual":
            ET.SubElement(ET.SubElement(el, "material", name="measured"), "color", rgba="0.85 0.55 0.2 1")
    robot.insert(0, ET.Comment(" " + (b.note + FRICTION_NOTE).replace("--", "-") + " "))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
