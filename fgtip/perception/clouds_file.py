"""The depth clouds a perception came from, as one .npz: enough to run perception
again offline (`load_clouds` gives back the PointClouds that `perceive` takes)."""
from __future__ import annotations

import os
import zipfile

import numpy as np

from core.errors import FgtipError
from core.interfaces import PointCloud


def save_clouds(path: str, clouds: list[PointCloud]) -> None:
    arrays = {"n": np.array(len(clouds))}
    for i, c in enumerate(clouds):
        arrays[f"{i}_points"] = np.asarray(c.points, float)
        arrays[f"{i}_base_T_camera"] = np.asarray(c.base_T_camera, float)
        arrays[f"{i}_t"] = np.array(c.t, float)
        arrays[f"{i}_serial"] = np.array(c.serial)
        arrays[f"{i}_intrinsics"] = np.array(c.intrinsics if c.intrinsics is not None else [], float)
        arrays[f"{i}_image_size"] = np.array(c.image_size if c.image_size is not None else [], int)
    part = path + ".part"
    with open(part, "wb") as f:
        np.savez(f, **arrays)  # float noise does not compress: zlib saved 8 % for 1.5 s
    os.replace(part, path)


def load_clouds(path: str) -> list[PointCloud]:
    """FgtipError naming the file when it is not such a record."""
    try:
        with np.load(path) as z:
            out = []
            for i in range(int(z["n"])):
                intr, size = z[f"{i}_intrinsics"], z[f"{i}_image_size"]
                out.append(PointCloud(t=float(z[f"{i}_t"]), points=z[f"{i}_points"], base_T_camera=z[f"{i}_base_T_camera"],
                                      serial=str(z[f"{i}_serial"]),
                                      intrinsics=tuple(float(v) for v in intr) if len(intr) else None,
                                      image_size=tuple(int(v) for v in size) if len(size) else None))
            return out
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise FgtipError(f"{path}: not a clouds file ({e})") from None
