"""Typed errors. Every message names the file (or option) and the field at fault, on one line."""


class FgtipError(Exception):
    """Base of every error the CLI reports as one line without a traceback."""


class TrialFormatError(FgtipError):
    """A trial directory, file or field does not follow the fgtip.trial/1 format."""


class DataQualityError(FgtipError):
    """The data are well-formed but cannot support an estimate (too many bad samples, no tilt)."""


class Interrupted(BaseException):
    """SIGINT or SIGTERM reached the session (fgtip.session.interrupts): a BaseException, as
    KeyboardInterrupt is, so that no `except Exception` takes it for a fault. The session stops
    safely on it - the finger off the object, what was recorded kept - and exits 128 + signum."""

    def __init__(self, signum: int, name: str):
        super().__init__(f"interrupted by {name}")
        self.signum, self.name = signum, name

    @property
    def exit_code(self) -> int:
        return 128 + self.signum
