"""Write the fgtip.trial/1 format (plain CSV, or gzip when the name ends in .gz)."""
from __future__ import annotations

import gzip
import json
import os

import numpy as np

from core.trial.records import FT_COLUMNS, POSE_COLUMNS, FtStream, PoseStream


def write_csv(path: str, columns: tuple[str, ...], rows: np.ndarray, fmt: list[str]) -> None:
    opener = gzip.open if path.endswith(".gz") else open
    tmp = path + ".part"
    with opener(tmp, "wt") as f:
        f.write(",".join(columns) + "\n")
        np.savetxt(f, rows, delimiter=",", fmt=fmt)
    os.replace(tmp, path)  # a reader never sees a half-written file


def write_ft(path: str, ft: FtStream) -> None:
    write_csv(path, FT_COLUMNS, np.column_stack([ft.t, ft.wrench]), ["%.6f"] + ["%.7g"] * 6)


def write_pose(path: str, pose: PoseStream) -> None:
    rows = np.column_stack([pose.t, pose.base_t_tip, pose.base_q_tip, pose.state])
    write_csv(path, POSE_COLUMNS, rows, ["%.6f"] + ["%.8g"] * 3 + ["%.9g"] * 4 + ["%d"])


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
