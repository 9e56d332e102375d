"""Typed driver faults. The session catches DriverError; each message is one line."""
from core.errors import FgtipError


class DriverError(FgtipError):
    """A driver could not do what was asked."""


class UnreachableError(DriverError):
    """A Cartesian target is outside the arm's workspace (no IK solution)."""


class JointLimitError(DriverError):
    """A joint target or an IK solution violates a joint limit."""


class SafetyLimitError(DriverError):
    """A force, torque, speed or workspace limit was exceeded; motion was stopped."""


class SensorTimeoutError(DriverError):
    """No sample arrived from a sensor within its timeout."""


class SensorSaturationError(DriverError):
    """A sensor channel reached its calibrated range."""
