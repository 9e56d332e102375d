"""Read and validate an fgtip.trial/1 directory. Errors name the file and the field."""
from __future__ import annotations

import gzip
import io
import json
import math
import os
import re
import zlib

import numpy as np

from core.errors import DataQualityError, TrialFormatError
from core.outcomes import Outcome
from core.trial.records import (
    FT_COLUMNS,
    POSE_COLUMNS,
    PUSH_STATES,
    SCHEMA,
    TRIAL_STATES,
    FtStream,
    Gaussian1,
    ObjectMeta,
    Pivot,
    PoseStream,
    Push,
    Trial,
    TrialSet,
)
from core.validate import Fields, key_text, one_line, show

MAX_NONFINITE_FRACTION = 0.05
# no measurement of this format comes near it (Unix time in seconds is 1.8e9); beyond it a value
# is a corruption, dropped as a non-finite one is (squares and sums of 1e12 stay finite)
MAX_ABS = 1e12
# A pivot axis may tilt this much from horizontal (vision noise); beyond it the frame is wrong.
MAX_AXIS_TILT_RAD = math.radians(3.0)
TRIAL_FILE = re.compile(r"^trial_(\d+)_ft\.csv(\.gz)?$")
# Per-trial keys: what can differ between trials of one object. The priors (x_c, width) and
# gravity are the object's and live in meta.json only.
OVERRIDE_KEYS = {"pivot", "edge", "press_attempts", "fingertip_radius", "tip_T_sensor", "group"}
OUTCOMES = tuple(o.value for o in Outcome if o is not Outcome.PULL_LIMITED)  # report.json's press_attempts


def find_file(directory: str, stem: str) -> str | None:
    """Path of `stem`.csv or `stem`.csv.gz in directory, or None."""
    for name in (stem + ".csv", stem + ".csv.gz"):
        path = os.path.join(directory, name)
        if os.path.exists(path):
            return path
    return None


def _read_text(path: str) -> str:
    try:
        if path.endswith(".gz"):
            with gzip.open(path, "rt") as f:
                return f.read()
        with open(path) as f:
            return f.read()
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as e:  # zlib's: a gzip damaged inside
        raise TrialFormatError(f"{path}: cannot read ({e.__class__.__name__}: {one_line(e)})") from None


def _complete_row(line: str, n: int) -> bool:
    fields = line.split(",")
    if len(fields) != n:
        return False
    try:
        [float(x) for x in fields]
    except ValueError:
        return False
    return True


def read_csv(path: str, columns: tuple[str, ...]) -> tuple[np.ndarray, list[str]]:
    """Rows of a CSV with exactly `columns` as its header. Non-finite rows (or beyond +-MAX_ABS)
    are dropped with a warning when they are at most 5 % of the file; more is a DataQualityError.
    A last row cut short (no newline after it, too few fields: a recording stopped mid-write) is
    dropped with a warning."""
    text = _read_text(path)
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise TrialFormatError(f"{path}: empty file (expected header {','.join(columns)})")
    header = tuple(c.strip() for c in lines[0].split(","))
    if header != columns:
        missing = [c for c in columns if c not in header]
        extra = [c for c in header if c not in columns]
        detail = (f"missing {','.join(missing)}" if missing else "") + \
                 ("; " if missing and extra else "") + (f"unexpected {','.join(extra)}" if extra else "")
        raise TrialFormatError(f"{path}: header: expected {','.join(columns)}"
                               + (f" ({detail})" if detail else " (wrong order)"))
    warnings = []
    if len(lines) > 2 and not text.endswith("\n") and not _complete_row(lines[-1], len(columns)):
        # a recording cut mid-row (core.trial.journal: power lost during a write)
        text = text[: text.rfind("\n") + 1]
        lines.pop()
        warnings.append(f"{os.path.basename(path)}: dropped its last row, cut short (the file ends mid-row)")
    if len(lines) < 2:
        raise TrialFormatError(f"{path}: no data rows after the header")
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2, dtype=float)
    except ValueError as e:
        raise TrialFormatError(f"{path}: unreadable row ({e})") from None
    if data.shape[1] != len(columns):
        raise TrialFormatError(f"{path}: rows have {data.shape[1]} fields, header has {len(columns)}")
    with np.errstate(invalid="ignore"):
        usable = np.isfinite(data) & (np.abs(data) <= MAX_ABS)
    finite = usable.all(axis=1)
    n_bad = int((~finite).sum())
    if n_bad:
        frac = n_bad / len(data)
        bad_cols = [columns[j] for j in range(len(columns)) if not usable[:, j].all()]
        if frac > MAX_NONFINITE_FRACTION:
            raise DataQualityError(f"{path}: {','.join(bad_cols)}: {n_bad} of {len(data)} rows "
                                   f"non-finite or beyond {MAX_ABS:.0e} ({100 * frac:.1f} % > 5 %): trial rejected")
        warnings.append(f"{os.path.basename(path)}: dropped {n_bad} non-finite rows "
                        f"({100 * frac:.2f} %) in {','.join(bad_cols)}")
        data = data[finite]
    t = data[:, 0]
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0)) + 1
        raise TrialFormatError(f"{path}: t_s: not strictly increasing at data row {i + 1} "
                               f"({t[i - 1]:.6f} then {t[i]:.6f})")
    return data, warnings


def read_ft(path: str) -> tuple[FtStream, list[str]]:
    data, w = read_csv(path, FT_COLUMNS)
    return FtStream(t=data[:, 0].copy(), wrench=data[:, 1:7].copy()), w


def read_pose(path: str, allowed_states: frozenset[int]) -> tuple[PoseStream, list[str]]:
    data, w = read_csv(path, POSE_COLUMNS)
    state = data[:, 8]
    bad = ~np.isin(state, sorted(allowed_states))
    if bad.any():
        i = int(np.argmax(bad))
        raise TrialFormatError(f"{path}: state: unknown id {state[i]:g} at data row {i + 1} "
                               f"(allowed {sorted(allowed_states)})")
    q = data[:, 4:8]
    norm = np.linalg.norm(q, axis=1)
    if (np.abs(norm - 1.0) > 1e-3).any():
        i = int(np.argmax(np.abs(norm - 1.0) > 1e-3))
        raise TrialFormatError(f"{path}: qx,qy,qz,qw: not a unit quaternion at data row {i + 1} "
                               f"(norm {norm[i]:.4f})")
    return PoseStream(t=data[:, 0].copy(), base_t_tip=data[:, 1:4].copy(),
                      base_q_tip=q / norm[:, None], state=state.astype(int)), w


# ---- meta.json ---------------------------------------------------------------------------
# The JSON files are checked by core.validate, as the cell file is: "FILE: FIELD must be ..., not ...".

def _fields(path: str, d: dict) -> Fields:
    return Fields(path, "", d, TrialFormatError, "an object")


def _unit_quaternion(f: Fields, key: str) -> np.ndarray:
    q = f.vector(key, 4)
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise f.error(key, f"is not a unit quaternion (norm {np.linalg.norm(q):.4g})")
    return q / np.linalg.norm(q)


def parse_pivot(f: Fields) -> Pivot:
    p = f.table("pivot")
    point = p.vector("point", 3)
    axis = p.vector("axis", 3)
    n = np.linalg.norm(axis)
    if n < 1e-9:
        raise p.error("axis", "is a zero vector")
    axis = axis / n
    tilt = math.asin(min(1.0, abs(axis[2])))
    if tilt > MAX_AXIS_TILT_RAD:
        raise p.error("axis", f"is not horizontal ({math.degrees(tilt):.1f} deg from the table plane; "
                              f"at most {math.degrees(MAX_AXIS_TILT_RAD):.0f})")
    return Pivot(point=point, axis=axis, sd_m=p.positive("sd_m"), sd_z_m=p.positive("sd_z_m", None))


def parse_gaussian(f: Fields, key: str, positive_mean: bool = True) -> Gaussian1 | None:
    """{mean, sd} under key, or None when it is absent or null."""
    g = f.table(key, default=None)
    if g is None:
        return None
    mean = g.positive("mean") if positive_mean else g.number("mean")
    return Gaussian1(mean, g.nonnegative("sd", 0.0))


def parse_tip_t_sensor(f: Fields) -> tuple[np.ndarray, np.ndarray]:
    t = f.table("tip_T_sensor")
    return t.vector("xyz", 3), _unit_quaternion(t, "qxyzw")


def load_json(path: str) -> dict:
    try:
        with open(path) as f:
            d = json.load(f)
    except FileNotFoundError:
        raise TrialFormatError(f"{path}: missing") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, RecursionError) as e:
        raise TrialFormatError(f"{path}: not valid JSON ({one_line(e)})") from None
    if not isinstance(d, dict):
        raise TrialFormatError(f"{path}: must be a JSON object, not {_fields(path, {}).kind(d)}")
    return d


def parse_meta(path: str, d: dict) -> ObjectMeta:
    f = _fields(path, d)
    if d.get("schema") != SCHEMA:
        raise f.error("schema", f"must be {SCHEMA!r}, not {show(d.get('schema'))}")
    gravity = f.positive("gravity", 9.81)
    radius = f.nonnegative("fingertip_radius", None)
    xyz, q = parse_tip_t_sensor(f)
    pivot = parse_pivot(f)
    x_c, width = parse_gaussian(f, "x_c"), parse_gaussian(f, "width")
    x_c_fallback = parse_gaussian(f, "vision_x_c_prior")
    gt = f.table("ground_truth", default=None)
    name = d.get("object")
    if name is not None:
        f.string("object", allow_empty=True)
    tool_mass, tool_com, pad_compliance, skid, comp_range = 0.0, np.zeros(3), 0.0, None, None
    tool = f.table("tool", default=None)
    if tool is not None:  # optional: the tool's weight and its fingertip pad (extension)
        if tool.raw("mass", None) is not None:  # for trials whose orientation changes after the tare
            tool_mass, tool_com = tool.nonnegative("mass"), tool.vector("com", 3)
        stiffness = tool.positive("pad_stiffness", None)  # a compliant fingertip pad [N/m]
        if stiffness is not None:
            pad_compliance = 1.0 / stiffness
        comp_range = tool.interval("pad_compliance_m_per_N", 0.0, math.inf, None)  # known within a range [m/N]
        if comp_range is not None:
            if stiffness is not None:
                raise tool.error("pad_compliance_m_per_N", "and pad_stiffness: give one, not both")
            pad_compliance = 0.5 * (comp_range[0] + comp_range[1])
        skid = tool.interval("skid_frac", 0.0, 1.0, None)  # a world-fixed finger's skid, fractions of r theta
        if skid is not None and radius is None:
            raise TrialFormatError(f"{path}: missing fingertip_radius (tool.skid_frac needs it)")
    push_q = _unit_quaternion(f, "push_base_q_tip") if d.get("push_base_q_tip") is not None else None
    known = {"schema", "gravity", "fingertip_radius", "tip_T_sensor", "pivot", "x_c", "width",
             "vision_x_c_prior", "ground_truth", "object", "tool", "push_base_q_tip"}
    return ObjectMeta(gravity=gravity, fingertip_radius=radius, tip_t_sensor=xyz, tip_q_sensor=q,
                      pivot=pivot, x_c=x_c, width=width, x_c_fallback=x_c_fallback, ground_truth=None if gt is None else gt.items,
                      tool_mass=tool_mass, tool_com=tool_com,
                      pad_compliance=pad_compliance, push_base_q_tip=push_q, skid_frac=skid,
                      pad_compliance_range=comp_range,
                      object=name, extra={k: v for k, v in d.items() if k not in known})


def apply_overrides(path: str, meta: ObjectMeta, d: dict) -> tuple[ObjectMeta, tuple[dict, ...]]:
    f = _fields(path, d)
    unknown = set(d) - OVERRIDE_KEYS
    if unknown:
        raise f.error(key_text(sorted(map(str, unknown))[0]),
                      f"is not a per-trial key (allowed: {', '.join(sorted(OVERRIDE_KEYS))})")
    kw = {}
    if "pivot" in d:
        kw["pivot"] = parse_pivot(f)
    if "edge" in d:
        kw["edge"] = f.one_of("edge", ("near", "far"))
    if "group" in d:
        kw["group"] = f.integer("group", 1, 10**6, "a positive integer")
    if "fingertip_radius" in d:
        kw["fingertip_radius"] = f.nonnegative("fingertip_radius")
    if "tip_T_sensor" in d:
        kw["tip_t_sensor"], kw["tip_q_sensor"] = parse_tip_t_sensor(f)
    return meta.with_overrides(**kw), parse_attempts(f)


def parse_attempts(f: Fields) -> tuple[dict, ...]:
    """press_attempts: [{press_N >= 0, outcome in OUTCOMES}, ...] as the recorder logged them."""
    return tuple({**a.items, "press_N": a.nonnegative("press_N"), "outcome": a.one_of("outcome", OUTCOMES)}
                 for a in f.tables("press_attempts", []))


# ---- the directory -----------------------------------------------------------------------

def read_trial_set(directory: str, meta_json: dict | None = None) -> TrialSet:
    """Read one object's directory. Format errors raise; a trial whose data are unusable
    (DataQualityError) is listed in `rejected` so the others can still be estimated. meta_json
    stands in for a directory without meta.json (a layout whose cell constants are known)."""
    if not os.path.isdir(directory):
        raise TrialFormatError(f"{directory}: not a directory")
    meta_path = os.path.join(directory, "meta.json")
    meta = parse_meta(meta_path, load_json(meta_path) if meta_json is None else meta_json)
    indices = sorted({int(m.group(1)) for name in os.listdir(directory)
                      if (m := TRIAL_FILE.match(name))})
    pose_only = sorted(n for n in os.listdir(directory) if re.match(r"^trial_\d+_pose\.csv(\.gz)?$", n))
    trials, rejected = [], []
    for idx in indices:
        stem = _trial_stem(directory, idx)
        ft_path = find_file(directory, f"{stem}_ft")
        pose_path = find_file(directory, f"{stem}_pose")
        if pose_path is None:
            raise TrialFormatError(f"{os.path.join(directory, stem + '_pose.csv')}: missing "
                                   f"(its {os.path.basename(ft_path)} exists)")
        tmeta, attempts = meta, ()
        override = os.path.join(directory, f"{stem}_meta.json")
        if os.path.exists(override):
            tmeta, attempts = apply_overrides(override, meta, load_json(override))
        try:
            ft, w1 = read_ft(ft_path)
            pose, w2 = read_pose(pose_path, TRIAL_STATES)
        except DataQualityError as e:
            rejected.append((idx, str(e)))
            continue
        trials.append(Trial(index=idx, ft=ft, pose=pose, meta=tmeta, source=directory,
                            warnings=tuple(w1 + w2), attempts=attempts))
    for name in pose_only:
        idx = int(re.match(r"^trial_(\d+)_", name).group(1))
        if idx not in indices:
            raise TrialFormatError(f"{os.path.join(directory, name)}: its trial_{idx:02d}_ft.csv is missing")
    push = None
    push_ft = find_file(directory, "push_ft")
    push_pose = find_file(directory, "push_pose")
    if push_pose is not None and push_ft is None:
        raise TrialFormatError(f"{os.path.join(directory, 'push_ft.csv')}: missing "
                               f"(its {os.path.basename(push_pose)} exists)")
    if push_ft:
        ft, w1 = read_ft(push_ft)
        pose, w2 = read_pose(push_pose, PUSH_STATES) if push_pose else (None, [])
        if pose is None:  # the public release records the push's F/T only
            w2 = ["push: no push_pose file: the slip force is taken from the F/T alone (the horizontal "
                  "force, the sensor's orientation held at " + ("meta.json's push_base_q_tip" if meta.push_base_q_tip
                                                                 is not None else "the first trial's rest pose") + ")"]
        push = Push(ft=ft, pose=pose, source=directory, warnings=tuple(w1 + w2))
    if not trials and not rejected and push is None:
        raise TrialFormatError(f"{directory}: no trial_XX_ft.csv[.gz] or push_ft.csv[.gz] files")
    return TrialSet(path=directory, meta=meta, trials=tuple(trials), push=push,
                    rejected=tuple(rejected))


def _trial_stem(directory: str, idx: int) -> str:
    for name in os.listdir(directory):
        m = TRIAL_FILE.match(name)
        if m and int(m.group(1)) == idx:
            return name.split("_ft.csv")[0]
    raise AssertionError(idx)
