"""Faults of an emulated network link (packet loss, reordering, delay, outages), applied by the
emulator's senders on the cell's own clock so that a run is repeatable whatever the host's load."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinkFaults:
    loss: float = 0.0  # probability that a packet is dropped
    reorder: float = 0.0  # probability that a packet is held back and sent after the next one
    delay_s: float = 0.0  # latency added to every packet [s], cell clock
    seed: int = 0

    def __post_init__(self):
        for name in ("loss", "reorder"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"link fault {name} must be in [0, 1), not {getattr(self, name)}")
        if self.delay_s < 0:
            raise ValueError(f"link delay must be >= 0, not {self.delay_s}")


class FaultyLink:
    """send(payload, t) passes payloads to deliver(payload) with the faults applied; t is the
    cell clock [s]. An outage (start_outage) drops everything until it ends."""

    def __init__(self, faults: LinkFaults, deliver: Callable[[bytes], None]):
        self.faults, self._deliver = faults, deliver
        self._rng = np.random.default_rng(faults.seed)
        self._held: bytes | None = None  # a packet held back for reordering
        self._queue: list[tuple[float, bytes]] = []  # (due [s], payload), delayed packets
        self._outage_until = -np.inf
        self.sent = self.dropped = self.reordered = 0

    def start_outage(self, t: float, duration_s: float) -> None:
        self._outage_until = max(self._outage_until, t + duration_s)

    def in_outage(self, t: float) -> bool:
        return t < self._outage_until

    def send(self, payload: bytes, t: float) -> None:
        if self.in_outage(t) or self._rng.random() < self.faults.loss:
            self.dropped += 1
        elif self._held is None and self._rng.random() < self.faults.reorder:
            self._held = payload
            self.reordered += 1
            return
        else:
            self._out(payload, t)
        if self._held is not None:  # after the next packet (or its drop), the held one
            held, self._held = self._held, None
            self._out(held, t)
        self.flush(t)

    def _out(self, payload: bytes, t: float) -> None:
        if self.faults.delay_s > 0:
            self._queue.append((t + self.faults.delay_s, payload))
        else:
            self._deliver(payload)
            self.sent += 1

    def flush(self, t: float) -> None:
        """Deliver the delayed packets that are due at t."""
        while self._queue and self._queue[0][0] <= t:
            self._deliver(self._queue.pop(0)[1])
            self.sent += 1
