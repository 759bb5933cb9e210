"""Errors of the bag layer."""

from barrel_ros.core.errors import BarrelError


class BagError(BarrelError):
    """A bag cannot be written or read (exists already, truncated, not a bag, missing topic)."""
