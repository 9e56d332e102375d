"""The session's output directory, written as the data arrive: meta.json once the object is seen,
the push after Mode 1, each tipped attempt as trial_XX (the fgtip.trial/1 format, so that
`python -m fgtip.estimate DIR` reproduces the session's estimate), the attempts that did not tip
under attempts/ (the estimator does not read them), the streams of the phase in contact as they
arrive (attempts/*_ft.csv and *_pose.csv, plain CSV: core.trial.journal; replaced by the phase's
files when it ends, left as they are by a killed process), the depth clouds meta.json's vision estimates
came from (perception_clouds.npz), and session.jsonl: one line per phase."""
from __future__ import annotations

import json
import os
import time

from core.errors import FgtipError
from core.interfaces import PointCloud
from core.trial.journal import StreamJournal
from core.trial.records import ObjectMeta, Push
from core.trial.writer import meta_json, write_ft, write_json, write_pose, write_push, write_trial
from fgtip.perception.clouds_file import save_clouds

CLOUDS_FILE = "perception_clouds.npz"


class SessionDirectory:
    def __init__(self, path: str):
        """FgtipError naming --out when the directory cannot be made or written, or already
        holds a session (nothing recorded is overwritten)."""
        self.path = path
        try:
            os.makedirs(path, exist_ok=True)
            probe = os.path.join(path, ".write_test")
            with open(probe, "w") as f:
                f.write("ok")
            os.remove(probe)
        except OSError as e:
            raise FgtipError(f"--out {path}: not writable ({e.strerror or e})") from None
        if os.path.exists(os.path.join(path, "meta.json")):
            raise FgtipError(f"--out {path}: already holds a session (meta.json); give an empty or new directory")
        if os.listdir(path):
            raise FgtipError(f"--out {path}: not empty; give an empty or new directory (its files could be read as trials)")
        self._log = os.path.join(path, "session.jsonl")

    @classmethod
    def reopen(cls, path: str) -> SessionDirectory:
        """A stopped session's directory, to go on writing into (fgtip.session.resume)."""
        d = cls.__new__(cls)
        d.path, d._log = path, os.path.join(path, "session.jsonl")
        return d

    def file(self, name: str) -> str:
        return os.path.join(self.path, name)

    def log(self, phase: str, **info) -> None:
        with open(self._log, "a") as f:
            f.write(json.dumps({"t_wall": round(time.time(), 3), "phase": phase, **info}, default=_plain) + "\n")

    def meta(self, meta: ObjectMeta, clouds: list[PointCloud] | None = None) -> None:
        """meta.json, and beside it the depth clouds its vision pivot, width and x_c prior came
        from (perception_clouds.npz: perception can be run on them again offline; None keeps the
        clouds already written)."""
        write_json(self.file("meta.json"), meta_json(meta))
        if clouds is not None:
            save_clouds(self.file(CLOUDS_FILE), clouds)

    def push(self, push: Push) -> None:
        write_push(self.path, push.ft, push.pose)

    def trial(self, index: int, ft, pose, overrides: dict) -> None:
        write_trial(self.path, index, ft, pose, overrides)

    def attempt_push(self, push: Push, info: dict) -> None:
        """A push without a slip onset (or cut short by a fault): under attempts/, not push_*."""
        d = self.file("attempts")
        os.makedirs(d, exist_ok=True)
        write_ft(os.path.join(d, "push_ft.csv.gz"), push.ft)
        write_pose(os.path.join(d, "push_pose.csv.gz"), push.pose)
        write_json(os.path.join(d, "push.json"), json.loads(json.dumps(info, default=_plain)))

    def journal(self, stem: str, info: dict) -> StreamJournal:
        """attempts/STEM_ft.csv and _pose.csv, appended while the phase runs, and STEM.json with
        info and outcome "running" (a killed process leaves it so)."""
        d = self.file("attempts")
        os.makedirs(d, exist_ok=True)
        write_json(os.path.join(d, stem + ".json"), json.loads(json.dumps({**info, "outcome": "running"}, default=_plain)))
        return StreamJournal(os.path.join(d, stem))

    def discard(self, journal: StreamJournal, stem: str | None = None) -> None:
        """The phase's files are written: its journal goes (and STEM.json, when the phase became
        a trial or the push rather than an attempt)."""
        journal.remove()
        if stem is not None:
            try:
                os.remove(os.path.join(self.file("attempts"), stem + ".json"))
                os.rmdir(self.file("attempts"))  # only when nothing else is kept there
            except OSError:
                pass

    def attempt(self, trial_index: int, k: int, ft, pose, info: dict) -> None:
        """An attempt that did not become trial_XX: its streams and what happened, kept."""
        d = self.file("attempts")
        os.makedirs(d, exist_ok=True)
        stem = os.path.join(d, f"trial_{trial_index:02d}_attempt_{k:02d}")
        if ft is not None and pose is not None:
            write_ft(stem + "_ft.csv.gz", ft)
            write_pose(stem + "_pose.csv.gz", pose)
        write_json(stem + ".json", json.loads(json.dumps(info, default=_plain)))


def _plain(v):
    """numpy scalars and arrays in JSON."""
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)
