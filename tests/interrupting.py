"""Start `python -m fgtip.session` from a shell script, as a service would, and signal it at a
moment its own recording shows (the running attempt's journal: core.trial.journal)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PULL = "3"  # STATE_PULL, the arc


def start(tmp_path, args: list[str]) -> subprocess.Popen:
    script = tmp_path / "run.sh"
    script.write_text(f'#!/usr/bin/env bash\nexec "{sys.executable}" -m fgtip.session "$@"\n')
    script.chmod(0o755)
    return subprocess.Popen([str(script), *args], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def pull_rows(path: str) -> int:
    """Complete pose rows in state 3 (the arc) of a journal, as far as it is written."""
    try:
        with open(path) as f:
            text = f.read()
    except FileNotFoundError:
        return 0
    return sum(1 for line in text.split("\n")[1:-1] if line.rsplit(",", 1)[-1] == PULL)


def wait_for_arc(proc: subprocess.Popen, journal_pose: str, rows: int = 50, timeout_s: float = 400.0) -> None:
    """Until the journal holds `rows` rows of the arc (the finger pressing and pulling)."""
    t_end = time.monotonic() + timeout_s
    while pull_rows(journal_pose) < rows:
        if proc.poll() is not None:
            raise AssertionError(f"the session ended before its arc: {proc.communicate()}")
        if time.monotonic() > t_end:
            proc.kill()
            raise AssertionError(f"no arc in {journal_pose} within {timeout_s:.0f} s")
        time.sleep(0.05)


def interrupt_mid_arc(proc: subprocess.Popen, out, sig: int, again: bool = False,
                      timeout_s: float = 300.0) -> tuple[int, str, str]:
    """Signal once trial 01's first attempt is on its arc; again: and on, every 0.25 s, while it
    stops. (exit code, stdout, stderr)"""
    wait_for_arc(proc, str(out / "attempts" / "trial_01_attempt_01_pose.csv"))
    proc.send_signal(sig)
    if again:  # every 0.25 s until it ends: signals that arrive together reach it as one
        t_end = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < t_end:
            time.sleep(0.25)
            try:
                proc.send_signal(sig)
            except ProcessLookupError:
                break
    try:
        o, e = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    return proc.returncode, o, e


def rows_in(path: str) -> int | None:
    """Complete rows of a growing CSV; None when it is not there."""
    try:
        with open(path) as f:
            return max(f.read().count("\n") - 1, 0)
    except FileNotFoundError:
        return None


def kill_at(proc: subprocess.Popen, journal_pose: str, rows: int, timeout_s: float = 400.0) -> tuple[float, bool]:
    """SIGKILL once the phase's journal holds `rows` pose rows, or at once when the phase has
    ended before it did (its journal gone: a moment between phases). (time.time() of the kill,
    whether the phase was running.)"""
    t_end, seen = time.monotonic() + timeout_s, False
    while True:
        n = rows_in(journal_pose)
        seen = seen or n is not None
        if (n is not None and n >= rows) or (seen and n is None) or proc.poll() is not None:
            break
        if time.monotonic() > t_end:
            break
        time.sleep(0.02)
    t_kill = time.time()
    proc.kill()
    proc.communicate(timeout=60)
    return t_kill, n is not None
