"""The words a session's records use, as enums: what an attempt met, how its arc stopped, what a
vision look saw, how an edge and a session ended. StrEnums, so they are the same strings in
report.json and session.jsonl as before and compare equal to them."""
from __future__ import annotations

from enum import StrEnum


class Outcome(StrEnum):
    """What one press-and-pull attempt's pull met first (planner/press_model: the onset model)."""
    TIPPED = "tipped"
    TABLE_SLID = "table_slid"
    FINGER_SLIPPED = "finger_slipped"
    PULL_LIMITED = "pull_limited"  # the arm's pull limit came first: nothing gave way below it
    ABORTED = "aborted"  # a driver fault or an internal error stopped it
    INTERRUPTED = "interrupted"  # SIGINT or SIGTERM stopped it (core.errors.Interrupted)

    def reported(self) -> Outcome:
        """report.json's vocabulary (fgtip.trial/1's press_attempts): a pull at its limit is aborted."""
        return Outcome.ABORTED if self is Outcome.PULL_LIMITED else self


class ArcStop(StrEnum):
    """Why an attempt's arc ended."""
    THETA_MAX = "theta_max"  # the planned arc's end
    ETA = "eta"  # the balancing moment fell to eta of its peak
    HOLD_BACK = "hold_back"  # the finger had to hold the object back
    PULL_LIMIT = "pull_limit"
    VISION = "vision"  # a look saw the finger slip or the table slide
    ZC_SD = "zc_sd"  # the live posterior's z_c SD reached --zc-sd-stop
    FAULT = "fault"


class Verdict(StrEnum):
    """What a vision look saw of the object against the arc."""
    FOLLOWS = "follows"
    FINGER_SLIPPED = "finger_slipped"
    TABLE_SLID = "table_slid"
    UNKNOWN = "unknown"  # the look could not tell (perception failed)


class EdgeStatus(StrEnum):
    """How one edge's press-and-pull, with its retries, ended."""
    TIPPED = "tipped"
    NOT_TIPPED = "not_tipped"  # the planner stopped, saying why
    UNREACHABLE = "unreachable"  # no arc the arm can run
    FAILED = "failed"  # a fault
    INTERRUPTED = "interrupted"  # SIGINT or SIGTERM stopped it


class SessionStatus(StrEnum):
    COMPLETE = "complete"
    LIMITED = "limited"  # mu_t only a bound, no tipping within the limits, or m not identified
    FAILED = "failed"  # a fault: partial data kept
    INTERRUPTED = "interrupted"  # SIGINT or SIGTERM: stopped safely, partial data kept
