"""Where a bench's figures come from: the command, the commit and whether the tree had local
changes, the date, the package version and the wall time. Every `--json` file carries it, so
docs/results.md can say which tree printed each figure."""
from __future__ import annotations

import datetime
import os
import platform
import subprocess
import sys

from fgtip import __version__

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", REPO, *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(argv: list[str], wall_s: float) -> dict:
    """The record written under "provenance" in a bench's JSON."""
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "command": "python -m fgtip.bench " + " ".join(argv),
        "commit": _git("rev-parse", "--short=7", "HEAD"),
        "local_changes": None if status is None else bool(status),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "fgtip_version": __version__,
        "python": sys.version.split()[0],
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "wall_s": round(wall_s, 1),
    }
