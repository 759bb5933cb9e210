"""Safety supervision of the sensor stream, shared by the observer and controller nodes.

:class:`StreamGuard` decides, sample by sample, whether the sensor stream is usable: a sample
is *invalid* if the encoder angle or a pressure is NaN/inf; the stream is *broken* before a
sample whose index jumps by more than ``stale_periods`` (samples were lost) or which arrives
more than ``stale_periods`` sample periods after the previous one; and the stream is *stale*
when no sample arrived for ``stale_periods`` periods (checked by a timer). The observer and the
controller apply the same rule to the same stream, so both restart together: the observer
re-initialises from the first valid sample after a break, and the controller commands 0 V from
the break until ``recovery_samples`` consecutive valid samples have passed, then zeroes its
integrators and resumes.

:func:`soft_limit` keeps the command from driving the barrel further past a soft angle limit.
"""

from __future__ import annotations

import dataclasses
import math

from barrel_ros.core.config import spec

_DEG = math.pi / 180.0


@dataclasses.dataclass(frozen=True)
class GuardParams:
    """Stream supervision (the ``safety.*`` parameters of the observer and controller).

    Attributes:
        stale_periods: A stream with no sample for this many sample periods is stale.
        recovery_samples: Consecutive valid samples required before control resumes.
        soft_min_angle: Soft lower angle limit: below it, commands that lower the barrel are
            replaced by 0 V [rad].
        soft_max_angle: Soft upper angle limit: above it, commands that raise the barrel are
            replaced by 0 V [rad].
    """

    stale_periods: int = spec(25, 'samples', (2, 10000), 'designed',
                              'No sample for this many periods: the stream is stale',
                              integer=True)
    recovery_samples: int = spec(5, 'samples', (1, 100000), 'designed',
                                 'Consecutive valid samples before control resumes',
                                 integer=True)
    soft_min_angle: float = spec(1.0 * _DEG, 'rad', (0.0, 1.3), 'designed',
                                 'Soft lower angle limit (inside the 0° end stop)')
    soft_max_angle: float = spec(74.0 * _DEG, 'rad', (0.02, 1.3089969389957472), 'designed',
                                 'Soft upper angle limit (inside the 75° end stop)')


class Verdict:
    """What :meth:`StreamGuard.sample` concluded (plain flags, no allocation per sample)."""

    VALID = 'valid'
    INVALID = 'invalid'
    RESTART = 'restart'


class StreamGuard:
    """Track one sensor stream's validity and continuity.

    Args:
        stale_periods: Allowed silence / index jump [samples].
        sample_period: Ts [s].
    """

    def __init__(self, stale_periods: int, sample_period: float) -> None:
        self.stale_periods = stale_periods
        self.sample_period = sample_period
        self.stale_after = stale_periods * sample_period
        self.last_index: int | None = None
        self.last_arrival: float | None = None
        self.broken = True  # nothing received yet
        self.invalid_samples = 0
        self.breaks = 0

    def sample(self, index: int, arrival: float, *values: float) -> str:
        """Classify sample ``index`` arriving at ``arrival`` [s, node clock].

        Returns:
            :attr:`Verdict.INVALID` for a non-finite value (the stream is then broken),
            :attr:`Verdict.RESTART` for the first valid sample after a break (or the very
            first), else :attr:`Verdict.VALID`.
        """
        gap = (self.last_index is not None and index - self.last_index > self.stale_periods) or (
            self.last_arrival is not None and arrival - self.last_arrival > self.stale_after)
        self.last_index = index
        self.last_arrival = arrival
        if gap and not self.broken:
            self.breaks += 1
            self.broken = True
        for v in values:
            if not math.isfinite(v):
                self.invalid_samples += 1
                if not self.broken:
                    self.breaks += 1
                self.broken = True
                return Verdict.INVALID
        if self.broken:
            self.broken = False
            return Verdict.RESTART
        return Verdict.VALID

    def is_stale(self, now: float) -> bool:
        """Whether no sample arrived for ``stale_periods`` periods by ``now``; marks a break."""
        if self.last_arrival is None:
            return False
        stale = now - self.last_arrival > self.stale_after
        if stale and not self.broken:
            self.breaks += 1
            self.broken = True
        return stale


def soft_limit(u: float, angle: float, low: float, high: float) -> tuple[float, bool]:
    """Replace a command that drives the barrel beyond a soft limit by 0 V.

    +u raises the barrel. Returns the command and whether it was limited.
    """
    if angle >= high and u > 0.0:
        return 0.0, True
    if angle <= low and u < 0.0:
        return 0.0, True
    return u, False
