"""Accuracy of the extended state observer against ground truth (numpy only).

Compares the observer's outputs ξ̂1, ξ̂2, ξ̂3, d̂ with the emulator's true angle θ, velocity θ̇,
acceleration θ̈ and lumped disturbance d1 after a settling time (the ω0 start-up ramp and the
initial transient are excluded). Without ground truth (rig data) the innovation y − ξ̂1 and the
sample-to-sample roughness of ξ̂3 are what can still be judged: they grow with ω0 and L.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from barrel_ros.core.errors import SignalError

FloatArray = npt.NDArray[np.float64]

#: Default settling time excluded from the comparison [s].
SETTLE = 0.5


@dataclasses.dataclass(frozen=True)
class ChannelError:
    """Error statistics of one estimate channel (estimate − truth).

    Attributes:
        name: Channel, e.g. ``'velocity'``.
        unit: SI unit of the statistics.
        rms: RMS error.
        max_abs: max |error|.
        mean: Mean error (bias).
        samples: Samples compared.
    """

    name: str
    unit: str
    rms: float
    max_abs: float
    mean: float
    samples: int


@dataclasses.dataclass(frozen=True)
class ObserverAccuracy:
    """Observer accuracy over a window.

    Attributes:
        channels: Per-channel errors (``position``, ``velocity``, ``acceleration``,
            ``disturbance`` where truth exists; ``innovation`` and ``acceleration_roughness``
            always).
        t_start: Start of the window [s].
    """

    channels: tuple[ChannelError, ...]
    t_start: float

    def channel(self, name: str) -> ChannelError:
        """The channel ``name``.

        Raises:
            KeyError: If there is no such channel.
        """
        for c in self.channels:
            if c.name == name:
                return c
        raise KeyError(f'no observer channel {name!r}; have {[c.name for c in self.channels]}')

    def to_dict(self) -> dict[str, dict[str, float | int | str]]:
        """``{channel: {rms, max_abs, mean, unit, samples}}`` in SI units."""
        return {c.name: {'rms': c.rms, 'max_abs': c.max_abs, 'mean': c.mean, 'unit': c.unit,
                         'samples': c.samples} for c in self.channels}


def _stats(name: str, unit: str, err: FloatArray) -> ChannelError:
    ok = err[np.isfinite(err)]
    if not ok.size:
        return ChannelError(name, unit, math.nan, math.nan, math.nan, 0)
    return ChannelError(name, unit, float(np.sqrt(np.mean(ok * ok))), float(np.abs(ok).max()),
                        float(ok.mean()), int(ok.size))


def observer_accuracy(
    t: npt.ArrayLike, measured_angle: npt.ArrayLike, estimate: npt.ArrayLike, *,
    true_angle: npt.ArrayLike | None = None, true_velocity: npt.ArrayLike | None = None,
    true_acceleration: npt.ArrayLike | None = None,
    true_disturbance: npt.ArrayLike | None = None, settle: float = SETTLE,
) -> ObserverAccuracy:
    """Observer errors (estimate − truth) after ``settle`` seconds.

    Args:
        t: Sample times [s].
        measured_angle: Encoder angle y [rad] (for the innovation).
        estimate: N×4 array ξ̂1 [rad], ξ̂2 [rad/s], ξ̂3 [rad/s²], d̂ [rad/s²].
        true_angle: θ [rad], if known.
        true_velocity: θ̇ [rad/s], if known.
        true_acceleration: θ̈ [rad/s²], if known.
        true_disturbance: d1 [rad/s²], if known.
        settle: Start-up excluded [s].

    Returns:
        The accuracy; NaN statistics (0 samples) for channels with no finite samples.

    Raises:
        SignalError: If the shapes disagree or the window is empty.
    """
    tt = np.asarray(t, dtype=np.float64)
    est = np.asarray(estimate, dtype=np.float64)
    y = np.asarray(measured_angle, dtype=np.float64)
    if est.ndim != 2 or est.shape[0] != tt.size or est.shape[1] < 4 or y.shape != tt.shape:
        msg = (f'observer accuracy: estimate must be N×4 and the angle N-long for N = {tt.size} '
               f'samples (got {est.shape}, {y.shape})')
        raise SignalError(msg)
    if not tt.size:
        raise SignalError('observer accuracy: no samples')
    keep = tt - tt[0] >= settle
    if not keep.any():
        raise SignalError(f'observer accuracy: settle={settle} s leaves no samples')
    channels: list[ChannelError] = []
    truths = (('position', 'rad', 0, true_angle), ('velocity', 'rad/s', 1, true_velocity),
              ('acceleration', 'rad/s^2', 2, true_acceleration),
              ('disturbance', 'rad/s^2', 3, true_disturbance))
    for name, unit, col, truth in truths:
        if truth is None:
            continue
        tr = np.asarray(truth, dtype=np.float64)
        if tr.shape != tt.shape:
            raise SignalError(f'observer accuracy: true {name} has shape {tr.shape}')
        channels.append(_stats(name, unit, (est[:, col] - tr)[keep]))
    channels.append(_stats('innovation', 'rad', (y - est[:, 0])[keep]))
    channels.append(_stats('acceleration_roughness', 'rad/s^2',
                           np.diff(est[:, 2])[keep[1:]] if tt.size > 1 else np.zeros(0)))
    return ObserverAccuracy(tuple(channels), float(tt[keep][0]))
