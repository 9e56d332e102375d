"""What a stopped session (interrupted, killed or failed) left in its directory, for
`fgtip.session --resume DIR`: the command line it ran with, meta.json, Mode 1's push, the trials
that tipped, the pivots chosen and the newest perception - and the check that the object in the
cell now is the one recorded, where it was."""
from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import dataclass, field

import numpy as np

from core.errors import DataQualityError, FgtipError
from core.trial.reader import load_json, parse_meta, read_trial_set
from core.trial.records import ObjectMeta, Push
from core.validate import Fields
from fgtip.estimator import push_slip
from fgtip.perception.result import Perception
from fgtip.preprocess.push import SlipMeasurement
from fgtip.settings import EstimatorSettings

ARGS_FILE = "session_args.json"
# how far the object may be from its newest recorded perception and still be "the same, where it
# was": a trial's return to rest moves it by a few mm; a person putting it back, by more
PIVOT_MOVE_M, AXIS_TURN_DEG = 0.015, 10.0
SIZE_TOL_M, SIZE_TOL_FRAC = 0.005, 0.05


class ResumeError(FgtipError):
    """The directory cannot be resumed, or the object in the cell is not the recorded one."""


@dataclass(frozen=True)
class RecordedTrial:
    index: int
    edge: str
    group: int
    press_attempts: tuple[dict, ...]


@dataclass
class RecordedSession:
    """A session directory as its stopped session left it.

    argv: the command line it was started with (session_args.json).
    meta: meta.json.
    seen: the newest perception session.jsonl logged (pivot, axis, width, top_height).
    pivots: (n, why) once chosen, else None.
    push: the slid push and its slip measurement; mode1: session.jsonl's Mode 1 line (None: Mode 1 did not end).
    trials: the trials that tipped, by index.
    """
    path: str
    argv: list[str]
    meta: ObjectMeta
    seen: dict
    pivots: tuple[int, str] | None
    push: Push | None
    slip: SlipMeasurement | None
    mode1: dict | None
    trials: dict[int, RecordedTrial] = field(default_factory=dict)

    @property
    def mode1_ended(self) -> bool:
        """Mode 1 ran to an outcome the session goes on from (not a fault, an interrupt or no reach)."""
        return self.mode1 is not None and self.mode1["result"] in ("slid", "stop_force", "no_slip")


def _log_lines(path: str) -> list[dict]:
    lines = []
    try:
        with open(os.path.join(path, "session.jsonl")) as f:
            for line in f:
                try:
                    lines.append(json.loads(line))
                except ValueError:  # the last line of a killed session may be cut short
                    continue
    except FileNotFoundError:
        pass
    return lines


def read_recorded(path: str, settings: EstimatorSettings = EstimatorSettings()) -> RecordedSession:
    """ResumeError (one line naming the file) when path is not a session's directory."""
    if not os.path.isdir(path):
        raise ResumeError(f"--resume {path}: not a directory")
    args_path = os.path.join(path, ARGS_FILE)
    if not os.path.exists(args_path):
        raise ResumeError(f"--resume {path}: no {ARGS_FILE}: not a directory fgtip.session started")
    d = load_json(args_path)
    argv = d.get("argv")
    if not isinstance(argv, list) or not all(isinstance(a, str) for a in argv):
        raise ResumeError(f"{args_path}: argv must be a list of strings")
    if "--resume" in argv or any(a.startswith("--resume=") for a in argv):
        raise ResumeError(f"{args_path}: argv must not hold --resume")
    if not os.path.exists(os.path.join(path, "meta.json")):
        raise ResumeError(f"--resume {path}: no meta.json: the session stopped before it saw the object; start anew")
    meta_path = os.path.join(path, "meta.json")
    meta = parse_meta(meta_path, load_json(meta_path))
    log_path = os.path.join(path, "session.jsonl")
    log = [x for x in _log_lines(path) if isinstance(x, dict)]
    seen = next((x for x in reversed(log) if x.get("phase") == "perceive"), None)
    if seen is None:
        raise ResumeError(f"{log_path}: no perception logged")
    f = Fields(log_path, "perceive: ", seen, ResumeError)
    seen = {"pivot": f.vector("pivot", 3), "axis": f.vector("axis", 3), "width": f.positive("width", None),
            "top_height": f.positive("top_height")}
    if not 0.5 < np.linalg.norm(seen["axis"]) < 2.0:
        raise f.error("axis", "must be a direction")
    pv = next((x for x in log if x.get("phase") == "pivots"), None)
    if pv is not None:
        f = Fields(log_path, "pivots: ", pv, ResumeError)
        pv = (f.integer("n", 1, 2), f.string("why", allow_empty=True))
    mode1 = next((x for x in log if x.get("phase") == "mode1"), None)
    if mode1 is not None:
        f = Fields(log_path, "mode1: ", mode1, ResumeError)
        mode1 = {"result": f.string("result"), "peak_N": f.nonnegative("peak_N", None) or 0.0,
                 "detail": f.string("detail", allow_empty=True, default=""),
                 # None: recorded before Mode 1 named the face it pushed
                 "face": None if mode1.get("face") is None else f.one_of("face", ("near", "left", "right"))}
    ts = read_trial_set(path) if _has_data(path) else None
    push, slip = (ts.push if ts else None), None
    if push is not None:
        try:
            slip = push_slip(ts, settings)
        except DataQualityError:
            slip = None
    trials = {}
    for tr in ts.trials if ts else ():
        trials[tr.index] = RecordedTrial(tr.index, tr.meta.edge, tr.meta.group if tr.meta.group is not None else tr.index,
                                         tuple(tr.attempts))
    return RecordedSession(path, list(argv), meta, seen, pv, push, slip, mode1, trials)


def _has_data(path: str) -> bool:
    return any(n.startswith(("trial_", "push_")) and ".csv" in n for n in os.listdir(path))


def differs(rec: RecordedSession, rest: Perception) -> str:
    """"" when rest is the recorded object where it was; else why not, in words."""
    was = rec.seen
    p0, a0 = was["pivot"], was["axis"] / np.linalg.norm(was["axis"])
    size = []
    for name, now, then in (("width", rest.width, was.get("width")), ("height", rest.top_height, was.get("top_height"))):
        if now is None or then is None:
            continue
        if abs(now - then) > max(SIZE_TOL_M, SIZE_TOL_FRAC * then):
            size.append(f"{name} {1e3 * now:.0f} mm, recorded {1e3 * then:.0f} mm")
    if size:
        return "a different object: " + "; ".join(size)
    moved = float(np.linalg.norm((rest.pivot_point - p0)[:2]))
    turned = math.degrees(math.acos(min(1.0, abs(float(rest.pivot_axis @ a0)))))
    if moved > PIVOT_MOVE_M or turned > AXIS_TURN_DEG:
        return (f"the object moved: its edge is {1e3 * moved:.0f} mm from where it was recorded (at most "
                f"{1e3 * PIVOT_MOVE_M:.0f}) and turned {turned:.0f} deg (at most {AXIS_TURN_DEG:.0f})")
    return ""


def set_aside(path: str) -> str:
    """The stopped run's attempts/ and report files moved to attempts/before_resume_N/ (kept, and
    out of the way of the attempts to come); that folder's name."""
    n = 1
    while os.path.exists(os.path.join(path, "attempts", f"before_resume_{n}")):
        n += 1
    dest = os.path.join(path, "attempts", f"before_resume_{n}")
    os.makedirs(dest)
    att = os.path.join(path, "attempts")
    for name in sorted(os.listdir(att)):
        if not name.startswith("before_resume_"):
            shutil.move(os.path.join(att, name), os.path.join(dest, name))
    for name in ("report.json", "report.html"):
        if os.path.exists(os.path.join(path, name)):
            shutil.move(os.path.join(path, name), os.path.join(dest, name))
    return dest
