"""The stream journal (core.trial.journal): rows reach the disk on the journal's own thread
within its period, whatever the recording loop does; the reader takes a journal as it is, a row
cut short at the end dropped with a warning."""
import time

import numpy as np
import pytest

from core.errors import TrialFormatError
from core.trial.journal import StreamJournal, read_mark
from core.trial.reader import read_ft, read_pose
from core.trial.records import TRIAL_STATES

pytestmark = pytest.mark.unit


def _rows(k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    t = 0.002 * np.arange(k0, k0 + n)
    ft = np.column_stack([t, np.tile([0.1, -0.2, 1.5, 0.01, 0.0, -0.02], (n, 1))])
    pose = np.column_stack([t, np.tile([0.4, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0, 3], (n, 1))])
    return ft, pose


class Source:
    """Rows as a recorder hands them over: those since the last call."""

    def __init__(self):
        self.given, self.recorded = 0, 0

    def record(self, n: int) -> None:
        self.recorded += n

    def __call__(self):
        out = _rows(self.given, self.recorded - self.given)
        self.given = self.recorded
        return out


def test_rows_reach_the_disk_within_the_period_without_the_loop_calling(tmp_path):
    src, stem = Source(), str(tmp_path / "a")
    j = StreamJournal(stem, every_s=0.05)
    j.follow(src)
    src.record(300)  # then the loop stalls (a vision look): nothing calls the journal
    time.sleep(0.3)
    mark = read_mark(stem)
    assert mark["pose_rows"] == mark["ft_rows"] == 300 and time.time() - mark["flushed_unix_s"] < 0.3
    ft, _ = read_ft(stem + "_ft.csv")  # readable while it grows
    assert len(ft.t) == 300
    j.close()


def test_close_writes_everything_and_remove_leaves_nothing(tmp_path):
    src, stem = Source(), str(tmp_path / "a")
    j = StreamJournal(stem, every_s=10.0)  # no turn before close
    j.follow(src)
    src.record(123)
    j.close()
    pose, _ = read_pose(stem + "_pose.csv", TRIAL_STATES)
    assert len(pose.t) == 123 and np.allclose(pose.t, 0.002 * np.arange(123))
    j.remove()
    assert list(tmp_path.iterdir()) == []


def test_a_row_cut_short_at_the_end_is_dropped_with_a_warning(tmp_path):
    src, stem = Source(), str(tmp_path / "a")
    j = StreamJournal(stem)
    j.follow(src)
    src.record(10)
    j.close()
    path = stem + "_ft.csv"
    with open(path, "ab") as f:
        f.write(b"0.020000,0.1,-0.2")  # power lost mid-row
    ft, warnings = read_ft(path)
    assert len(ft.t) == 10 and any("cut short" in w for w in warnings)


def test_a_bad_row_that_ends_the_line_is_still_an_error(tmp_path):
    path = tmp_path / "x_ft.csv"
    path.write_text("t_s,fx,fy,fz,tx,ty,tz\n0,1,2,3,4,5,6\n0.1,1,2\n")  # a newline after it: written so
    with pytest.raises(TrialFormatError, match="x_ft.csv"):
        read_ft(str(path))
