"""The body as MJCF for MuJoCo, built with mujoco.MjSpec: a free body with the explicit inertial
(MuJoCo does not derive it from the mesh), the mesh geom with mu_t.

MuJoCo combines two geoms' friction by the larger unless one has the higher priority, whose
friction is then used: the object's geom has priority 1, so on a table of friction 1 (priority 0)
it slides at mu_t. The torsional and rolling coefficients are MuJoCo's defaults. The model's
option asks for elliptic friction cones and impratio 10, MuJoCo's documented way to stiffen
friction against slip (docs/export.md gives the figures with and without)."""
from __future__ import annotations

from fgtip.export.asset import Body

PRIORITY = 1
IMPRATIO = 10.0
# A convex mesh on a plane gets a contact at each vertex within the geom's margin; with none a body
# standing on an edge touched at one vertex and turned about it (a 15 s replay drifted 17 cm
# sideways). margin = gap: detected within 1 mm, active only once they touch.
CONTACT_MARGIN_M = 1e-3
NOSLIP_ITERATIONS = 10
FRICTION_NOTE = (" Friction: the geom's priority 1 makes its friction (mu_t) the contact's against any geom of "
                 "priority 0 (MuJoCo takes the larger of two equal-priority frictions). The option's elliptic cone "
                 "and impratio 10 hold static friction: with MuJoCo's defaults (pyramidal, 1) this object crept "
                 "under 96 % of mu_t m g and its tipping edge slid (fgtip.export.behaviour); a scene that "
                 "attaches this body keeps its own options.")


def mjcf_text(b: Body, mesh_file: str, mesh_bytes: bytes) -> str:
    """mesh_file: the mesh's path relative to the MJCF file; mesh_bytes its content (MjSpec
    compiles the model to write it)."""
    import mujoco
    spec = mujoco.MjSpec()
    spec.assets = {mesh_file: mesh_bytes}
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    spec.modelname = b.name
    spec.comment = b.note + FRICTION_NOTE
    mesh = spec.add_mesh()
    mesh.name, mesh.file = b.name, mesh_file
    body = spec.worldbody.add_body()
    body.name = b.name
    body.add_freejoint()
    body.explicitinertial = True
    body.mass = b.mass
    body.ipos = b.com
    I = b.inertia
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    geom = body.add_geom()
    geom.name = b.name
    geom.type = mujoco.mjtGeom.mjGEOM_MESH
    geom.meshname = b.name
    geom.friction = [b.values.mu_t, 0.005, 0.0001]
    geom.priority = PRIORITY
    geom.margin = geom.gap = CONTACT_MARGIN_M  # found within 1 mm, pushing only on contact
    geom.condim = 4  # with torsional friction: an edge resists turning about one contact
    geom.rgba = [0.85, 0.55, 0.2, 1.0]
    return spec.to_xml()
