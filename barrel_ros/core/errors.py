"""Exceptions raised by the barrel_ros core.

All subclass :class:`ValueError` (bad input) so callers can catch them generically, and each
message names the offending item and how to fix it.
"""


class BarrelError(ValueError):
    """Base class of every error raised for bad input to the core."""


class ParameterError(BarrelError):
    """A parameter is missing, of the wrong type, non-finite, out of range or inconsistent.

    Attributes:
        key: Dotted name of the parameter (for example ``valve.rated_flow``).
    """

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f'{key}: {message}')
        self.key = key


class ConfigFileError(BarrelError):
    """A configuration file cannot be read or parsed."""


class TrajectoryError(BarrelError):
    """A trajectory request the rig cannot follow (target outside range, bad timing)."""


class SignalError(BarrelError):
    """A measurement or command is NaN, infinite or outside its physical range."""
