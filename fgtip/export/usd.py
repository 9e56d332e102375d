"""The body as USD (usd-core), with UsdPhysics: a rigid body prim whose MassAPI holds the mass, the
CoM and the principal inertia (diagonalInertia in the frame principalAxes turns to), a mesh with
CollisionAPI (convex hull) and a physics material with mu_t.

Friction: UsdPhysics leaves the combine rule to the engine (PhysX averages by default); the
material also applies PhysxMaterialAPI by name and sets its combine mode "min"
(physxMaterial:frictionCombineMode; usd-core has no PhysxSchema to author it with), meant to give
mu_t on a table of friction 1 in Isaac. Not checked here: there is no PhysX on this machine."""
from __future__ import annotations

import numpy as np

from fgtip.export.asset import Body


def principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(principal moments, quaternion w, x, y, z of the principal axes in the body's frame)."""
    from scipy.spatial.transform import Rotation
    vals, vecs = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(vecs) < 0:
        vecs[:, 2] *= -1
    x, y, z, w = Rotation.from_matrix(vecs).as_quat()
    return vals, np.array([w, x, y, z])


def write_usd(path: str, b: Body, mesh) -> None:
    """mesh: the trimesh.Trimesh in {P}, embedded as a UsdGeom.Mesh."""
    from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdPhysics, UsdShade, Vt
    name = Tf.MakeValidIdentifier(b.name)  # a prim path: "blue-mug" becomes "blue_mug"
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    root = UsdGeom.Xform.Define(stage, f"/{name}")
    stage.SetDefaultPrim(root.GetPrim())
    root.GetPrim().SetDocumentation(b.note + " Friction: see the material's combine mode.")
    UsdPhysics.RigidBodyAPI.Apply(root.GetPrim())
    mass = UsdPhysics.MassAPI.Apply(root.GetPrim())
    mass.CreateMassAttr(float(b.mass))
    mass.CreateCenterOfMassAttr(Gf.Vec3f(*map(float, b.com)))
    moments, q = principal(b.inertia)
    mass.CreateDiagonalInertiaAttr(Gf.Vec3f(*map(float, moments)))
    mass.CreatePrincipalAxesAttr(Gf.Quatf(float(q[0]), Gf.Vec3f(*map(float, q[1:]))))
    geom = UsdGeom.Mesh.Define(stage, f"/{name}/collision")
    geom.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, v)) for v in mesh.vertices]))
    geom.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(mesh.faces)))
    geom.CreateFaceVertexIndicesAttr(Vt.IntArray([int(i) for i in np.asarray(mesh.faces).ravel()]))
    geom.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    geom.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.85, 0.55, 0.2)]))
    UsdPhysics.CollisionAPI.Apply(geom.GetPrim())
    UsdPhysics.MeshCollisionAPI.Apply(geom.GetPrim()).CreateApproximationAttr(UsdPhysics.Tokens.convexHull)
    mat = UsdShade.Material.Define(stage, f"/{name}/physics_material")
    pm = UsdPhysics.MaterialAPI.Apply(mat.GetPrim())
    pm.CreateStaticFrictionAttr(float(b.values.mu_t))
    pm.CreateDynamicFrictionAttr(float(b.values.mu_t))
    mat.GetPrim().AddAppliedSchema("PhysxMaterialAPI")  # PhysxSchema's, not in usd-core: applied by name
    mat.GetPrim().CreateAttribute("physxMaterial:frictionCombineMode", Sdf.ValueTypeNames.Token).Set("min")
    UsdShade.MaterialBindingAPI.Apply(geom.GetPrim()).Bind(mat, UsdShade.Tokens.weakerThanDescendants, "physics")
    stage.GetRootLayer().Save()
