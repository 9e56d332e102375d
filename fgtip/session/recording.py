"""The session's rerun recording (recording.rrd): each perception (clouds, object, footprint,
pivot, press points), the fingertip path, the wrench, the arc's angle and the vision tilt of each
attempt, and the live posterior (mean and SD of m, z_c, x_c, mu_t) over the session's time."""
from __future__ import annotations

import numpy as np
import rerun as rr

from core.errors import FgtipError
from fgtip.perception.record import log_perception


class SessionRecording:
    def __init__(self, path: str):
        self.rec = rr.RecordingStream("fgtip-session")
        try:
            self.rec.save(path)
        except Exception as e:  # rerun's errors carry no common base class
            raise FgtipError(f"{path}: cannot write the recording ({e})") from None
        self.t = 0.0  # the session's stream time [s]: attempts follow each other on it
        self._n = 0

    def perception(self, rest, why: str, clouds=()) -> None:
        """clouds: the cameras' (the first perception's: the rest only log the object)."""
        self._n += 1
        self.rec.set_time("perception", sequence=self._n)
        self.rec.set_time("session_s", duration=self.t)
        log_perception(self.rec, list(clouds), rest, root="world/perception")
        self.rec.log("log/phase", rr.TextLog(f"perceive {why}"))

    def push(self, out) -> None:
        ft, pose = out.push.ft, out.push.pose
        self._streams("push", ft, pose)
        if out.slip is not None:
            self.rec.log("log/phase", rr.TextLog(f"Mode 1: slip onset f_t = {out.slip.f_t:.3f} N"))
        self.t += float(ft.t[-1]) + 1.0

    def look(self, look) -> None:
        if look.vision is not None:
            self.rec.log("attempt/vision_tilt_deg", rr.Scalars(np.degrees(look.vision.tilt_rad)))
            self.rec.log("attempt/pivot_shift_mm", rr.Scalars(1e3 * look.vision.pivot_shift_m))

    def attempt(self, index: int, k: int, res) -> None:
        if res.ft is None:
            return
        self._streams(f"trial_{index:02d}", res.ft, res.pose)
        for t, theta, est in res.track:
            self.rec.set_time("session_s", duration=self.t + t)
            self.rec.log("attempt/arc_deg", rr.Scalars(np.degrees(theta)))
            for name, (mean, sd) in est.items():
                if mean is not None:
                    self.rec.log(f"posterior/{name}/mean", rr.Scalars(mean))
                    self.rec.log(f"posterior/{name}/sd", rr.Scalars(sd))
        self.rec.log("log/phase", rr.TextLog(f"trial {index:02d} attempt {k}: {res.outcome} ({res.stop})"))
        self.t += float(res.ft.t[-1]) + 1.0

    def _streams(self, name: str, ft, pose) -> None:
        step = max(1, len(pose.t) // 500)
        self.rec.set_time("session_s", duration=self.t)
        self.rec.log(f"world/fingertip/{name}", rr.LineStrips3D([pose.base_t_tip[::step]], colors=(230, 120, 20)))
        for i in range(0, len(ft.t), 10):  # 50 Hz of the 500 Hz wrench
            self.rec.set_time("session_s", duration=self.t + float(ft.t[i]))
            for j, ch in enumerate(("fx", "fy", "fz")):
                self.rec.log(f"wrench/{ch}", rr.Scalars(float(ft.wrench[i, j])))

    def close(self) -> None:
        self.rec.flush()
