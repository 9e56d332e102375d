"""Write the fgtip.trial/1 format (plain CSV, or gzip when the name ends in .gz)."""
from __future__ import annotations

import gzip
import json
import os

import numpy as np

from core.trial.records import FT_COLUMNS, POSE_COLUMNS, SCHEMA, FtStream, ObjectMeta, Pivot, PoseStream


def write_csv(path: str, columns: tuple[str, ...], rows: np.ndarray, fmt: list[str]) -> None:
    tmp = path + ".part"
    # gzip level 6 (zlib's default) rather than gzip.open's 9: compression in about half the
    # time for ~1 % more bytes (a 22 000-row F/T stream)
    opener = (lambda p, mode: gzip.open(p, mode, compresslevel=6)) if path.endswith(".gz") else open
    with opener(tmp, "wt") as f:
        f.write(",".join(columns) + "\n")
        np.savetxt(f, rows, delimiter=",", fmt=fmt)
    os.replace(tmp, path)  # a reader never sees a half-written file


FT_FMT = ["%.6f"] + ["%.7g"] * 6
POSE_FMT = ["%.6f"] + ["%.8g"] * 3 + ["%.9g"] * 4 + ["%d"]


def write_ft(path: str, ft: FtStream) -> None:
    write_csv(path, FT_COLUMNS, np.column_stack([ft.t, ft.wrench]), FT_FMT)


def write_pose(path: str, pose: PoseStream) -> None:
    rows = np.column_stack([pose.t, pose.base_t_tip, pose.base_q_tip, pose.state])
    write_csv(path, POSE_COLUMNS, rows, POSE_FMT)


def write_json(path: str, d: dict) -> None:
    tmp = path + ".part"
    with open(tmp, "w") as f:
        json.dump(d, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def write_trial(directory: str, index: int, ft: FtStream, pose: PoseStream,
                overrides: dict | None = None, gz: bool = True) -> None:
    os.makedirs(directory, exist_ok=True)
    ext = ".csv.gz" if gz else ".csv"
    write_ft(os.path.join(directory, f"trial_{index:02d}_ft{ext}"), ft)
    write_pose(os.path.join(directory, f"trial_{index:02d}_pose{ext}"), pose)
    if overrides:
        write_json(os.path.join(directory, f"trial_{index:02d}_meta.json"), overrides)


def write_push(directory: str, ft: FtStream, pose: PoseStream | None, gz: bool = True) -> None:
    """push_ft, and push_pose unless the push was recorded without one."""
    os.makedirs(directory, exist_ok=True)
    ext = ".csv.gz" if gz else ".csv"
    write_ft(os.path.join(directory, f"push_ft{ext}"), ft)
    if pose is not None:
        write_pose(os.path.join(directory, f"push_pose{ext}"), pose)


def pivot_json(p: Pivot) -> dict:
    """meta.json's pivot record (also a trial's own, in trial_XX_meta.json)."""
    d = {"point": [float(x) for x in p.point], "axis": [float(x) for x in p.axis], "sd_m": float(p.sd_m)}
    if p.sd_z_m is not None:
        d["sd_z_m"] = float(p.sd_z_m)
    return d


def meta_json(m: ObjectMeta) -> dict:
    """meta.json of a typed record: the inverse of core.trial.reader.parse_meta (per-trial keys
    - edge, group - go to trial_XX_meta.json instead)."""
    def vec(v):
        return [float(x) for x in v]

    d = {"schema": SCHEMA, "gravity": float(m.gravity)}
    if m.fingertip_radius is not None:
        d["fingertip_radius"] = float(m.fingertip_radius)
    d["tip_T_sensor"] = {"xyz": vec(m.tip_t_sensor), "qxyzw": vec(m.tip_q_sensor)}
    tool = {"mass": float(m.tool_mass), "com": vec(m.tool_com)}
    if m.pad_compliance_range is not None:
        tool["pad_compliance_m_per_N"] = vec(m.pad_compliance_range)
    elif m.pad_compliance > 0:
        tool["pad_stiffness"] = float(f"{1.0 / m.pad_compliance:.12g}")  # the k it came from, not 1/(1/k)
    if m.skid_frac is not None:
        tool["skid_frac"] = vec(m.skid_frac)
    d["tool"] = tool
    if m.object is not None:
        d["object"] = m.object
    d["pivot"] = pivot_json(m.pivot)
    for name, key in (("x_c", "x_c"), ("width", "width"), ("x_c_fallback", "vision_x_c_prior")):
        g = getattr(m, name)
        if g is not None:
            d[key] = {"mean": float(g.mean), "sd": float(g.sd)}
    if m.push_base_q_tip is not None:
        d["push_base_q_tip"] = vec(m.push_base_q_tip)
    if m.ground_truth is not None:
        d["ground_truth"] = dict(m.ground_truth)
    return {**m.extra, **d}  # a carried key never overrides one the reader interprets
