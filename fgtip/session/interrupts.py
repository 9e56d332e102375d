"""SIGINT (Ctrl-C) and SIGTERM (a service manager, a container stop) as one core.errors.Interrupted
in the main thread, once. The session then stops safely: the arm stops, the running attempt's
streams are kept, the finger retreats, the report is written (fgtip.session.execute). A signal
after the first does not cut that short - on hardware the finger may be pressing on the object -
it only says so, and how to force-quit (SIGKILL: `kill -9 PID`; the controller then stops the arm
on its own EGM timeout)."""
from __future__ import annotations

import os
import signal
import sys

from core.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupts:
    """A context: the handlers while it is open, the previous ones after. `first` holds the
    first signal's Interrupted once one came."""

    def __init__(self, prog: str, own_process: bool = False):
        """own_process: the command's own process - on leaving, later signals are ignored instead
        of the previous handlers coming back (the interpreter's shutdown is not cut short)."""
        self.prog, self.own_process = prog, own_process
        self.first: Interrupted | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> Interrupts:
        for s in SIGNALS:
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._previous.items():
            signal.signal(s, signal.SIG_IGN if self.own_process else h)

    def _handle(self, signum, frame) -> None:
        if self.first is None:
            self.first = Interrupted(signum, signal.Signals(signum).name)
            raise self.first
        print(f"{self.prog}: {signal.Signals(signum).name} again: still stopping safely (the finger retreats, "
              f"the data are written); to force-quit: kill -9 {os.getpid()}", file=sys.stderr, flush=True)

    def hold(self) -> None:
        """From now on a first signal is only remembered, not raised (the report is being written:
        it finishes); `first` tells the caller one came."""
        for s in SIGNALS:
            signal.signal(s, self._remember)

    def _remember(self, signum, frame) -> None:
        if self.first is None:
            self.first = Interrupted(signum, signal.Signals(signum).name)
        print(f"{self.prog}: {signal.Signals(signum).name}: finishing the report first; to force-quit: "
              f"kill -9 {os.getpid()}", file=sys.stderr, flush=True)
