"""A contact phase's raw streams on disk while they are recorded: plain fgtip.trial/1 CSVs (the
reader's format, so a directory left by a killed process reads as it is). A thread of the
journal's own takes the rows recorded since its last turn every `every_s` seconds, appends them
(one write per file) and fsyncs, then rewrites STEM_journal.json: how many rows are on disk and
when. A killed process loses at most the rows of its last `every_s` seconds, however the
recording loop is paced; the loop never waits for the disk.

A file cut mid-row (power lost during a write) reads with its last row dropped
(core.trial.reader.read_csv)."""
from __future__ import annotations

import io
import json
import os
import threading
import time
from collections.abc import Callable

import numpy as np

from core.trial.records import FT_COLUMNS, POSE_COLUMNS
from core.trial.writer import FT_FMT, POSE_FMT, write_json

EVERY_S = 0.5  # [s] between flushes: half the one second the journal may lose

# rows since the last call: (F/T rows, pose rows) in the trial files' column order
Rows = Callable[[], tuple[np.ndarray, np.ndarray]]


def csv_rows(rows: np.ndarray, fmt: list[str]) -> bytes:
    buf = io.StringIO()
    np.savetxt(buf, rows, delimiter=",", fmt=fmt)
    return buf.getvalue().encode()


class StreamJournal:
    """STEM_ft.csv and STEM_pose.csv, growing while follow()'s source records."""

    def __init__(self, stem: str, every_s: float = EVERY_S):
        self.ft_path, self.pose_path, self.mark_path = stem + "_ft.csv", stem + "_pose.csv", stem + "_journal.json"
        self.every_s = every_s
        self.rows_on_disk = [0, 0]
        self._files = []
        for path, columns in ((self.ft_path, FT_COLUMNS), (self.pose_path, POSE_COLUMNS)):
            f = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by close()
            f.write((",".join(columns) + "\n").encode())
            self._files.append(f)
        self._source: Rows | None = None
        self._stop = threading.Event()
        self._error: OSError | None = None
        self._thread: threading.Thread | None = None
        self._flush()

    def follow(self, source: Rows) -> None:
        """Start taking source's rows every every_s seconds."""
        self._source = source
        self._thread = threading.Thread(target=self._run, name="stream-journal", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.every_s):
            self._turn()
        self._turn()  # what came after the last turn

    def _turn(self) -> None:
        if self._error is not None or self._source is None:
            return
        try:
            ft, pose = self._source()
            for i, (f, rows, fmt) in enumerate(zip(self._files, (ft, pose), (FT_FMT, POSE_FMT))):
                if len(rows):
                    f.write(csv_rows(rows, fmt))
                    self.rows_on_disk[i] += len(rows)
            self._flush()
        except OSError as e:  # the disk refused: the rows are still in the recorder's memory
            self._error = e

    def _flush(self) -> None:
        for f in self._files:
            os.fsync(f.fileno())
        write_json(self.mark_path, {"ft_rows": self.rows_on_disk[0], "pose_rows": self.rows_on_disk[1],
                                    "flushed_unix_s": round(time.time(), 3), "every_s": self.every_s})

    def close(self) -> None:
        """Everything the source recorded is on disk when this returns (unless the disk refused
        once: then the final files, written from memory, hold it). The source is not read after."""
        if self._thread is not None and self._thread.is_alive():
            self._stop.set()
            self._thread.join()
        for f in self._files:
            f.close()

    def remove(self) -> None:
        """The journal is no longer needed: its rows went into the phase's final files."""
        self.close()
        for path in (self.ft_path, self.pose_path, self.mark_path):
            try:
                os.remove(path)
            except FileNotFoundError:
                pass


def read_mark(stem: str) -> dict:
    """STEM_journal.json: rows on disk and the last flush's time."""
    with open(stem + "_journal.json") as f:
        return json.load(f)
