"""Typed perception faults; each message is one line naming the input at fault."""
from core.errors import FgtipError


class PerceptionError(FgtipError):
    """The clouds do not support the geometry the session needs."""


class EmptyCloudError(PerceptionError):
    """A camera returned no valid depth (empty cloud, or every pixel NaN)."""


class NoTableError(PerceptionError):
    """No table plane under the workspace."""


class NoObjectError(PerceptionError):
    """Nothing stands on the table in the workspace."""


class ObjectsTouchingError(PerceptionError):
    """The object in front of the robot touches another one: its footprint is not one object's."""


class PartlyOutOfViewError(PerceptionError):
    """The object reaches the edge of the workspace the cameras cover."""
