"""Read and validate an fgtip.trial/1 directory. Errors name the file and the field."""
from __future__ import annotations

import gzip
import io
import json
import math
import os
import re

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

MAX_NONFINITE_FRACTION = 0.05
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
    except (OSError, EOFError, UnicodeDecodeError) as e:
        raise TrialFormatError(f"{path}: cannot read ({e.__class__.__name__}: {e})") from None


def read_csv(path: str, columns: tuple[str, ...]) -> tuple[np.ndarray, list[str]]:
    """Rows of a CSV with exactly `columns` as its header. Non-finite rows are dropped with a
    warning when they are at most 5 % of the file; more is a DataQualityError."""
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
    if len(lines) < 2:
        raise TrialFormatError(f"{path}: no data rows after the header")
    try:
        data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2, dtype=float)
    except ValueError as e:
        raise TrialFormatError(f"{path}: unreadable row ({e})") from None
    if data.shape[1] != len(columns):
        raise TrialFormatError(f"{path}: rows have {data.shape[1]} fields, header has {len(columns)}")
    warnings = []
    finite = np.isfinite(data).all(axis=1)
    n_bad = int((~finite).sum())
    if n_bad:
        frac = n_bad / len(data)
        bad_cols = [columns[j] for j in range(len(columns)) if not np.isfinite(data[:, j]).all()]
        if frac > MAX_NONFINITE_FRACTION:
            raise DataQualityError(f"{path}: {','.join(bad_cols)}: {n_bad} of {len(data)} rows "
                                   f"non-finite ({100 * frac:.1f} % > 5 %): trial rejected")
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

def _num(src: str, field: str, value, positive=False, nonneg=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TrialFormatError(f"{src}: {field}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise TrialFormatError(f"{src}: {field}: must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise TrialFormatError(f"{src}: {field}: must be >= 0, got {value!r}")
    return float(value)


def _vec(src: str, field: str, value, n: int) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise TrialFormatError(f"{src}: {field}: expected a list of {n} numbers, got {value!r}")
    return np.array([_num(src, f"{field}[{i}]", v) for i, v in enumerate(value)])


def _obj(src: str, field: str, value) -> dict:
    if not isinstance(value, dict):
        raise TrialFormatError(f"{src}: {field}: expected an object, got {value!r}")
    return value


def _require(src: str, field: str, d: dict, key: str):
    if key not in d:
        raise TrialFormatError(f"{src}: {field + '.' if field else ''}{key}: missing")
    return d[key]


def parse_pivot(src: str, value) -> Pivot:
    d = _obj(src, "pivot", value)
    point = _vec(src, "pivot.point", _require(src, "pivot", d, "point"), 3)
    axis = _vec(src, "pivot.axis", _require(src, "pivot", d, "axis"), 3)
    n = np.linalg.norm(axis)
    if n < 1e-9:
        raise TrialFormatError(f"{src}: pivot.axis: zero vector")
    axis = axis / n
    tilt = math.asin(min(1.0, abs(axis[2])))
    if tilt > MAX_AXIS_TILT_RAD:
        raise TrialFormatError(f"{src}: pivot.axis: not horizontal ({math.degrees(tilt):.1f} deg "
                               f"from the table plane; at most {math.degrees(MAX_AXIS_TILT_RAD):.0f})")
    sd = _num(src, "pivot.sd_m", _require(src, "pivot", d, "sd_m"), positive=True)
    sd_z = _num(src, "pivot.sd_z_m", d["sd_z_m"], positive=True) if d.get("sd_z_m") is not None else None
    return Pivot(point=point, axis=axis, sd_m=sd, sd_z_m=sd_z)


def parse_gaussian(src: str, field: str, value, positive_mean=True) -> Gaussian1:
    d = _obj(src, field, value)
    mean = _num(src, f"{field}.mean", _require(src, field, d, "mean"), positive=positive_mean)
    sd = _num(src, f"{field}.sd", d.get("sd", 0.0), nonneg=True)
    return Gaussian1(mean, sd)


def parse_tip_t_sensor(src: str, value) -> tuple[np.ndarray, np.ndarray]:
    d = _obj(src, "tip_T_sensor", value)
    xyz = _vec(src, "tip_T_sensor.xyz", _require(src, "tip_T_sensor", d, "xyz"), 3)
    q = _vec(src, "tip_T_sensor.qxyzw", _require(src, "tip_T_sensor", d, "qxyzw"), 4)
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise TrialFormatError(f"{src}: tip_T_sensor.qxyzw: not a unit quaternion")
    return xyz, q / np.linalg.norm(q)


def load_json(path: str) -> dict:
    try:
        with open(path) as f:
            d = json.load(f)
    except FileNotFoundError:
        raise TrialFormatError(f"{path}: missing") from None
    except (OSError, json.JSONDecodeError) as e:
        raise TrialFormatError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(d, dict):
        raise TrialFormatError(f"{path}: expected a JSON object")
    return d


def parse_meta(path: str, d: dict) -> ObjectMeta:
    if d.get("schema") != SCHEMA:
        raise TrialFormatError(f"{path}: schema: expected {SCHEMA!r}, got {d.get('schema')!r}")
    gravity = _num(path, "gravity", d.get("gravity", 9.81), positive=True)
    radius = (_num(path, "fingertip_radius", d["fingertip_radius"], nonneg=True)
              if d.get("fingertip_radius") is not None else None)
    xyz, q = parse_tip_t_sensor(path, _require(path, "", d, "tip_T_sensor"))
    pivot = parse_pivot(path, _require(path, "", d, "pivot"))
    x_c = parse_gaussian(path, "x_c", d["x_c"]) if d.get("x_c") is not None else None
    width = parse_gaussian(path, "width", d["width"]) if d.get("width") is not None else None
    gt = d.get("ground_truth")
    if gt is not None:
        _obj(path, "ground_truth", gt)
    name = d.get("object")
    if name is not None and not isinstance(name, str):
        raise TrialFormatError(f"{path}: object: expected a name (string), got {name!r}")
    tool_mass, tool_com, pad_compliance, skid, comp_range = 0.0, np.zeros(3), 0.0, None, None
    if d.get("tool") is not None:  # optional: the tool's weight and its fingertip pad (extension)
        tool = _obj(path, "tool", d["tool"])
        if tool.get("mass") is not None:  # for trials whose orientation changes after the tare
            tool_mass = _num(path, "tool.mass", tool["mass"], nonneg=True)
            tool_com = _vec(path, "tool.com", _require(path, "tool", tool, "com"), 3)
        if tool.get("pad_stiffness") is not None:  # a compliant fingertip pad [N/m]
            pad_compliance = 1.0 / _num(path, "tool.pad_stiffness", tool["pad_stiffness"], positive=True)
        if tool.get("pad_compliance_m_per_N") is not None:  # known within a range [m/N]
            if tool.get("pad_stiffness") is not None:
                raise TrialFormatError(f"{path}: tool.pad_compliance_m_per_N: give it or tool.pad_stiffness, not both")
            lo, hi = _vec(path, "tool.pad_compliance_m_per_N", tool["pad_compliance_m_per_N"], 2)
            if not 0 <= lo <= hi:
                raise TrialFormatError(f"{path}: tool.pad_compliance_m_per_N: expected 0 <= lo <= hi, got {[lo, hi]}")
            pad_compliance, comp_range = 0.5 * (lo + hi), (float(lo), float(hi))
        if tool.get("skid_frac") is not None:  # a world-fixed finger's skid, fractions of r theta
            lo, hi = _vec(path, "tool.skid_frac", tool["skid_frac"], 2)
            if not 0 <= lo <= hi <= 1:
                raise TrialFormatError(f"{path}: tool.skid_frac: expected 0 <= lo <= hi <= 1, got {[lo, hi]}")
            if radius is None:
                raise TrialFormatError(f"{path}: fingertip_radius: missing (tool.skid_frac needs it)")
            skid = (float(lo), float(hi))
    push_q = None
    if d.get("push_base_q_tip") is not None:
        push_q = _vec(path, "push_base_q_tip", d["push_base_q_tip"], 4)
        if abs(np.linalg.norm(push_q) - 1.0) > 1e-3:
            raise TrialFormatError(f"{path}: push_base_q_tip: not a unit quaternion")
        push_q = push_q / np.linalg.norm(push_q)
    known = {"schema", "gravity", "fingertip_radius", "tip_T_sensor", "pivot", "x_c", "width",
             "ground_truth", "object", "tool", "push_base_q_tip"}
    return ObjectMeta(gravity=gravity, fingertip_radius=radius, tip_t_sensor=xyz, tip_q_sensor=q,
                      pivot=pivot, x_c=x_c, width=width, ground_truth=gt, tool_mass=tool_mass, tool_com=tool_com,
                      pad_compliance=pad_compliance, push_base_q_tip=push_q, skid_frac=skid,
                      pad_compliance_range=comp_range,
                      object=name, extra={k: v for k, v in d.items() if k not in known})


def apply_overrides(path: str, meta: ObjectMeta, d: dict) -> tuple[ObjectMeta, tuple[dict, ...]]:
    unknown = set(d) - OVERRIDE_KEYS
    if unknown:
        raise TrialFormatError(f"{path}: {sorted(unknown)[0]}: not a per-trial key "
                               f"(allowed: {', '.join(sorted(OVERRIDE_KEYS))})")
    kw = {}
    if "pivot" in d:
        kw["pivot"] = parse_pivot(path, d["pivot"])
    if "edge" in d:
        if d["edge"] not in ("near", "far"):
            raise TrialFormatError(f"{path}: edge: expected 'near' or 'far', got {d['edge']!r}")
        kw["edge"] = d["edge"]
    if "group" in d:
        if not isinstance(d["group"], int) or isinstance(d["group"], bool) or d["group"] < 1:
            raise TrialFormatError(f"{path}: group: expected a positive integer, got {d['group']!r}")
        kw["group"] = d["group"]
    if "fingertip_radius" in d:
        kw["fingertip_radius"] = _num(path, "fingertip_radius", d["fingertip_radius"], nonneg=True)
    if "tip_T_sensor" in d:
        kw["tip_t_sensor"], kw["tip_q_sensor"] = parse_tip_t_sensor(path, d["tip_T_sensor"])
    return meta.with_overrides(**kw), parse_attempts(path, d.get("press_attempts", []))


def parse_attempts(path: str, attempts) -> tuple[dict, ...]:
    """press_attempts: [{press_N >= 0, outcome in OUTCOMES}, ...] as the recorder logged them."""
    if not isinstance(attempts, list):
        raise TrialFormatError(f"{path}: press_attempts: expected a list of objects")
    out = []
    for i, a in enumerate(attempts):
        a = _obj(path, f"press_attempts[{i}]", a)
        press = _num(path, f"press_attempts[{i}].press_N", _require(path, f"press_attempts[{i}]", a, "press_N"),
                     nonneg=True)
        outcome = _require(path, f"press_attempts[{i}]", a, "outcome")
        if outcome not in OUTCOMES:
            raise TrialFormatError(f"{path}: press_attempts[{i}].outcome: expected one of {', '.join(OUTCOMES)}, "
                                   f"got {outcome!r}")
        out.append({**a, "press_N": press, "outcome": outcome})
    return tuple(out)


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
