"""Objects in the sim cell: placement on the table in front of the robot, and their state."""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation

from core.models import irb120 as K
from drivers.sim.robot import HOME
from drivers.sim.world import SimWorld
from planner.push_plan import PushSettings, push_orientation
from scenes.objects import ObjectError, ObjectSpec

TABLE_X = (-0.6, 1.4)  # table extent in {B} [m] (SimWorld's table)
# pybullet grows a mesh's collision shape by its contact margin: a mesh body rests this far above
# the table and tips on edges rounded by it, which the cameras do not see
# (EstimatorSettings.contact_margin_m). A box primitive (the paper's box, the monitor) rests on the
# table itself; how its edge moves as it tips was not measured. tests/test_sim_objects.py measures
# both rests; docs/decisions/rolling-edge.md the mesh's roll.
CONTACT_MARGIN_M = 1e-3
TABLE_Y = (-1.0, 1.0)


@dataclass
class PlacedObject:
    spec: ObjectSpec
    body: int
    base_T_object: np.ndarray  # at placement: the object frame {P} in {B}

    def near_edge(self) -> tuple[np.ndarray, np.ndarray]:
        """(a point on the near edge, the edge direction y_O) in {B} at placement; x_O = y_O x z."""
        x_P = self.base_T_object[:3, 0]
        p = self.base_T_object[:3, 3] + self.spec.near_edge_x * x_P
        return p, np.cross([0, 0, 1.0], x_P)


def object_orientation(yaw: float) -> np.ndarray:
    """At yaw 0 the object's x_P (towards its near edge) points back at the robot (-x_B)."""
    return Rotation.from_euler("z", math.pi + yaw).as_matrix()


def place(world: SimWorld, spec: ObjectSpec, x: float, y: float, yaw: float) -> PlacedObject:
    """Put the object on the table with its frame {P} at (x, y) and the given yaw."""
    if not (TABLE_X[0] + 0.1 < x < TABLE_X[1] - 0.1 and TABLE_Y[0] + 0.1 < y < TABLE_Y[1] - 0.1):
        raise ObjectError(f"pose ({x:.3f}, {y:.3f}): off the table")
    R = object_orientation(yaw)
    _check_reach(world, spec, x, y, R)
    with tempfile.TemporaryDirectory() as d:
        for name, text in spec.meshes.items():
            with open(os.path.join(d, name), "w") as f:
                f.write(text)
        path = spec.source or os.path.join(d, spec.name + ".urdf")  # a user's URDF finds its meshes beside it
        if spec.source is None:
            with open(path, "w") as f:
                f.write(spec.urdf)
        try:
            body = pb.loadURDF(path, basePosition=[x, y, 0.0], baseOrientation=Rotation.from_matrix(R).as_quat(),
                               flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=world.client)
        except pb.error as e:
            raise ObjectError(f"{spec.name}: pybullet could not load the URDF ({e})") from None
    # Bullet's velocity-level friction creeps under a sustained tangential load: without an
    # anchor the tipping box's edge crept 0.5 mm towards the robot over 12 deg, and the table
    # reaction's moment about the edge (N x 0.5 mm) biased z_c by -3 %. Real static friction holds.
    pb.changeDynamics(body, -1, frictionAnchor=1, physicsClientId=world.client)
    world.set_finger_friction_against(spec.mu_t)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (x, y, 0.0)
    return PlacedObject(spec, body, T)


PUSH = PushSettings()  # its finger angles: the sim's reach check takes the push's own


def _check_reach(world: SimWorld, spec: ObjectSpec, x: float, y: float, base_R_object: np.ndarray) -> None:
    """The arm must reach the two points it will work at: the near edge's press point (12 mm in,
    the finger down or tilted up to 60 deg towards the robot, which brings a tall object's top
    within reach) and low on the near face or a side face (the push, the finger 45, 60 or 75 deg down:
    planner.push_plan's angles). IK decides; the session's own check (fgtip.session.reach) plans the whole
    push and arc."""
    if math.hypot(x, y) < 0.2:
        raise ObjectError(f"pose ({x:.3f}, {y:.3f}): {math.hypot(x, y):.2f} m from the robot base, inside its footprint")
    x_P = base_R_object[:, 0]  # towards the robot at yaw 0
    edge = np.array([x, y, 0.0]) + spec.near_edge_x * x_P
    r = world.settings.tool.tip_radius
    face_robot = Rotation.from_euler("z", math.atan2(-x_P[1], -x_P[0])).as_matrix()  # finger x along -x_P
    press = [face_robot @ Rotation.from_euler("y", math.radians(90 - tilt)).as_matrix() for tilt in (0, 30, 45, 60)]
    angles = (PUSH.finger_down_deg, *PUSH.finger_down_alternatives_deg)
    # the push on the near face, or on a side face (fgtip.session.reach.push_faces), its half-depth
    # taken as half the width here: the session plans the real one
    y_P, middle = base_R_object[:, 1], edge - 0.5 * spec.width * x_P
    pushes = [(edge + (r + 0.004) * x_P + [0, 0, 0.013], R) for R in (push_orientation(-x_P, deg) for deg in angles)]
    for side in (1.0, -1.0):
        at = middle + side * (0.5 * spec.width + r + 0.004) * y_P + [0, 0, 0.013]
        pushes += [(at, push_orientation(-side * y_P, deg)) for deg in angles]
    targets = (("press point", [(edge - 0.012 * x_P + [0, 0, spec.top_height + r], R) for R in press]),
               ("push point", pushes))
    flange_T_tip = world.settings.tool.flange_T_tip()
    for what, poses in targets:
        errors = []
        for p, R in poses:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            try:
                K.inverse(T, flange_T_tip, HOME)
                break
            except K.IKError as e:
                errors.append(str(e))
        else:
            raise ObjectError(f"pose ({x:.3f}, {y:.3f}): the {what} is out of its reach ({errors[0]})")


def object_pose(world: SimWorld, obj: PlacedObject) -> np.ndarray:
    """base_T_object now: pybullet reports the inertial frame, shifted back to {P}."""
    pos, q = pb.getBasePositionAndOrientation(obj.body, physicsClientId=world.client)
    com_in_P = np.array(pb.getDynamicsInfo(obj.body, -1, physicsClientId=world.client)[3])
    R = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
    T = np.eye(4)
    T[:3, :3] = R  # inertial axes are the link's (URDF inertial rpy 0)
    T[:3, 3] = np.asarray(pos) - R @ com_in_P
    return T


def yaw_of(T: np.ndarray) -> float:
    return float(math.atan2(T[1, 0], T[0, 0]))


def yaw_change(T0: np.ndarray, T1: np.ndarray) -> float:
    """Yaw of T1 relative to T0 [rad], wrapped to (-pi, pi]."""
    d = yaw_of(T1) - yaw_of(T0)
    return float((d + math.pi) % (2 * math.pi) - math.pi)
