"""Typed errors. Every message names the file (or option) and the field at fault, on one line."""


class FgtipError(Exception):
    """Base of every error the CLI reports as one line without a traceback."""


class TrialFormatError(FgtipError):
    """A trial directory, file or field does not follow the fgtip.trial/1 format."""


class DataQualityError(FgtipError):
    """The data are well-formed but cannot support an estimate (too many bad samples, no tilt)."""
