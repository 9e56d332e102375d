"""In-memory records of the fgtip.trial/1 directory format (docs/design.md, "Contracts").

All arrays are SI; time in [s]. A stream's rows are sorted by strictly increasing time.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

FT_COLUMNS = ("t_s", "fx", "fy", "fz", "tx", "ty", "tz")
POSE_COLUMNS = ("t_s", "x", "y", "z", "qx", "qy", "qz", "qw", "state")

STATE_PRESS, STATE_HOLD, STATE_PULL, STATE_RETURN, STATE_RETRACT, STATE_PUSH = 1, 2, 3, 4, 5, 6
TRIAL_STATES = frozenset({STATE_PRESS, STATE_HOLD, STATE_PULL, STATE_RETURN, STATE_RETRACT})
PUSH_STATES = frozenset({STATE_PUSH, STATE_RETRACT})

SCHEMA = "fgtip.trial/1"


@dataclass(frozen=True)
class FtStream:
    """Wrench on the tool in {S}, tared out of contact."""

    t: np.ndarray  # shape=(N,) [s]
    wrench: np.ndarray  # shape=(N, 6) force [N] then torque [N m]


@dataclass(frozen=True)
class PoseStream:
    """Fingertip ball-centre pose in {B} and the controller state per row."""

    t: np.ndarray  # shape=(N,) [s]
    base_t_tip: np.ndarray  # shape=(N, 3) [m]
    base_q_tip: np.ndarray  # shape=(N, 4) quaternion x, y, z, w
    state: np.ndarray  # shape=(N,) int


@dataclass(frozen=True)
class Pivot:
    """Vision pivot in {B}: a point on the edge and the edge direction y_O (horizontal)."""

    point: np.ndarray  # shape=(3,) [m]
    axis: np.ndarray  # shape=(3,) unit
    sd_m: float  # [m] per horizontal/vertical offset component in the tipping plane
    sd_z_m: float | None = None  # [m] the vertical one when it is known better (the table plane); None: sd_m

    @property
    def sd_xz(self) -> tuple[float, float]:
        return self.sd_m, self.sd_m if self.sd_z_m is None else self.sd_z_m


@dataclass(frozen=True)
class Gaussian1:
    mean: float
    sd: float


@dataclass(frozen=True)
class ObjectMeta:
    """meta.json, possibly merged with a trial's overrides."""

    gravity: float  # [m/s^2]
    fingertip_radius: float | None  # [m]; optional offline (the estimate does not need it)
    tip_t_sensor: np.ndarray  # shape=(3,) sensor origin in the fingertip frame [m]
    tip_q_sensor: np.ndarray  # shape=(4,) x, y, z, w
    pivot: Pivot
    x_c: Gaussian1 | None = None  # prior on the CoM distance from the near (true) edge [m]
    tool_mass: float = 0.0  # [kg] of everything behind the sensor's gauges (tool gravity)
    tool_com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # its CoM in {S} [m]
    pad_compliance: float = 0.0  # [m/N] fingertip pad, 1 / stiffness; 0: a rigid finger
    # a compliance known only within (lo, hi) [m/N] (pad and top face): pad_compliance is its
    # middle, and the estimate carries the range's spread
    pad_compliance_range: tuple[float, float] | None = None
    # how far the contact skids along the face relative to the object, as fractions (lo, hi) of
    # r theta (a world-fixed finger); None: the finger turns with the object (no skid term)
    skid_frac: tuple[float, float] | None = None
    width: Gaussian1 | None = None  # footprint width along x_O [m]
    # vision's x_c prior (meta.json "vision_x_c_prior"), kept by a session that planned two pivots
    # (x_c then absent): the estimate falls back to it when no far-edge trial was recorded
    x_c_fallback: Gaussian1 | None = None
    edge: str = "near"  # "near" | "far": the edge this trial tips over
    group: int | None = None  # trials of one group (a session trial's near and far edge) are estimated together
    ground_truth: dict | None = None
    object: str | None = None
    # fingertip orientation in {B} during a push recorded without a pose stream (x, y, z, w);
    # None: the first trial's rest orientation
    push_base_q_tip: np.ndarray | None = None
    extra: dict = field(default_factory=dict)  # keys we carry but do not interpret

    def with_overrides(self, **kw) -> ObjectMeta:
        return replace(self, **kw)


@dataclass(frozen=True)
class Trial:
    index: int
    ft: FtStream
    pose: PoseStream
    meta: ObjectMeta
    source: str  # directory path, for messages
    warnings: tuple[str, ...] = ()
    attempts: tuple[dict, ...] = ()  # press attempts if the recorder logged them


@dataclass(frozen=True)
class Push:
    """A Mode 1 push. pose is None when only push_ft was recorded (the public release): the
    slip force then comes from the F/T alone, with the sensor's orientation assumed constant."""

    ft: FtStream
    pose: PoseStream | None
    source: str
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class TrialSet:
    """One object's directory: shared meta, its press-and-pull trials and the optional push."""

    path: str
    meta: ObjectMeta
    trials: tuple[Trial, ...]
    push: Push | None
    rejected: tuple[tuple[int, str], ...] = ()  # (trial index, reason) of trials that cannot be used
