"""The vision check while the object tips: does it follow the arc? A finger that slips leaves the
object behind (its vision tilt lags the arc's); a table slide moves the pivot. One look: both
clouds, the arm cut out by its capsules at its joint angles, the rest cloud registered onto them
(fgtip.perception.tilt)."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from core.models.irb120 import body_capsules
from core.outcomes import Verdict
from fgtip.perception.errors import PerceptionError
from fgtip.perception.result import Perception
from fgtip.perception.tilt import VisionTilt, look_region, tilt_from_clouds


@dataclass(frozen=True)
class SlipCheckSettings:
    first_deg: float = 1.5  # the first look, once the arc has turned this far
    every_deg: float = 3.0  # then every this many degrees, and at the stop
    # the vision tilt may lag the arc's by this much (its error with the arm in view is
    # <= 0.52 deg in the perception bench; the pad's give adds a little under load)
    tilt_tolerance_deg: float = 1.2
    tilt_tolerance_share: float = 0.2  # ... or this share of the arc's angle, whichever is larger
    # the pivot may move this far [m]: the bench's pivot holds within 1.4 mm while tipping
    slide_m: float = 0.004


@dataclass(frozen=True)
class Look:
    theta_cmd_rad: float  # the arc's angle when the clouds were taken
    verdict: Verdict
    vision: VisionTilt | None
    detail: str = ""


def edge_rest(rest: Perception, pivot_point: np.ndarray, axis: np.ndarray) -> Perception:
    """The rest perception seen from the edge the object tips over (a far edge: its point, and
    the axis reversed so that the tilt is positive over it)."""
    return replace(rest, pivot_point=np.asarray(pivot_point, float), pivot_axis=np.asarray(axis, float))


def verdict(theta_cmd: float, v: VisionTilt, s: SlipCheckSettings) -> tuple[Verdict, str]:
    """Whether the object follows the arc, from one vision tilt; and why not, in words."""
    if abs(v.pivot_shift_m) > s.slide_m:
        return Verdict.TABLE_SLID, (f"the pivot moved {1e3 * v.pivot_shift_m:+.1f} mm along x_O at "
                              f"{math.degrees(theta_cmd):.1f} deg of arc")
    tol = max(math.radians(s.tilt_tolerance_deg), s.tilt_tolerance_share * theta_cmd)
    lag = theta_cmd - v.tilt_rad
    if abs(lag) > tol:
        return Verdict.FINGER_SLIPPED, (f"vision sees {math.degrees(v.tilt_rad):.1f} deg of tilt where the arc is at "
                                  f"{math.degrees(theta_cmd):.1f} deg: the fingertip left the object")
    return Verdict.FOLLOWS, ""


class SlipCheck:
    """due(): is a look due at this arc angle; look(): take it. capture() gives the cameras'
    clouds now.

    A look takes 0.1-0.6 s (capture and registration). The session runs it on a worker thread
    while the rig holds the servo loop at the arc's angle and records (fgtip.session.mode2,
    Rig.hold_while); the sim's world waits for it instead, so sim runs stay deterministic."""

    def __init__(self, capture, rest_edge: Perception, flange_T_tip: np.ndarray,
                 s: SlipCheckSettings = SlipCheckSettings()):
        self.capture, self.rest, self.flange_T_tip, self.s = capture, rest_edge, flange_T_tip, s
        self.looks: list[Look] = []
        self._next = math.radians(s.first_deg)

    def due(self, theta_cmd: float) -> bool:
        return theta_cmd >= self._next

    def look(self, theta_cmd: float, q: np.ndarray) -> Look:
        self._next = theta_cmd + math.radians(self.s.every_deg)
        clouds = self.capture(look_region(self.rest, theta_cmd))
        robot = tuple(body_capsules(q, self.flange_T_tip))
        try:
            v = tilt_from_clouds(clouds, self.rest, robot=robot, guess_tilt_rad=theta_cmd)
        except PerceptionError as e:
            out = Look(theta_cmd, Verdict.UNKNOWN, None, str(e))
        else:
            name, why = verdict(theta_cmd, v, self.s)
            out = Look(theta_cmd, name, v, why)
        self.looks.append(out)
        return out
