"""PI control with velocity feed-forward, the paper's industrial baseline.

    e = θd − θ   [rad]   (the paper never defines e; θ − θd would be positive feedback),
    I += T·e     [rad·s] (conditional integration, see below),
    u = clip(kp·e + ki·I + kv·ẋd, ±u_max)   [V]   with kv = kv (ẋd ≥ 0) or kv_descending (ẋd < 0).

The velocity feed-forward may differ by direction: with the asymmetric cylinder the rig's
steady velocity per volt is ~2.7× larger ascending than descending
(:meth:`~barrel_ros.core.control.nominal.NominalPlant.velocity_gain`); the ``tuned`` preset
derives both from it, the ``paper`` preset has one kv for both directions.

+u raises the barrel, so a barrel below the reference (e > 0) gives u > 0. While u is
saturated, the integral step is discarded if it would drive u further into the same limit.
The PIVF has no sliding variable: :attr:`ControlOutput.s` is NaN.

Gains are stored per radian; the ``paper`` preset gives them per 14-bit encoder count
(kp = 0.02 V/count = 52.15 V/rad, see ``config.UNIT_CONVERSIONS``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from barrel_ros.core.config import spec
from barrel_ros.core.control.law import ControlOutput, ControlSample
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.errors import ParameterError, SignalError

_COUNT = 2.0 * math.pi / 16384.0


@dataclass(frozen=True)
class PivfParams:
    """Gains of :class:`PivfController` (defaults: the paper's, read per encoder count).

    Attributes:
        kp: Proportional gain [V/rad].
        ki: Integral gain [V/(rad·s)].
        kv: Velocity feed-forward gain while ascending, ẋd ≥ 0 [V·s/rad].
        kv_descending: Velocity feed-forward gain while descending, ẋd < 0 [V·s/rad].
        u_max: Valve command limit [V].
    """

    kp: float = spec(0.02 / _COUNT, 'V/rad', (0.0, 1e5), 'paper (0.02 V/count)', 'P gain')
    ki: float = spec(0.005 / _COUNT, 'V/(rad*s)', (0.0, 1e5), 'paper (0.005 V/(count·s))',
                     'I gain')
    kv: float = spec(0.004 / _COUNT, 'V*s/rad', (0.0, 1e5), 'paper (0.004 V·s/count)',
                     'Velocity feed-forward gain (ascending, ẋd ≥ 0)')
    kv_descending: float = spec(0.004 / _COUNT, 'V*s/rad', (0.0, 1e5),
                                'paper (0.004 V·s/count, one kv for both directions)',
                                'Velocity feed-forward gain (descending, ẋd < 0)')
    u_max: float = spec(10.0, 'V', (0.01, 100.0), 'paper', 'Valve command limit')


class PivfController:
    """PI + velocity feed-forward (see the module docstring). ``update`` is plain float math.

    A :class:`~barrel_ros.core.control.law.Controller`: it uses the measured (encoder) angle of
    the sample and the reference's position and velocity, as the paper's industrial loop does.
    """

    name: ClassVar[str] = 'pivf'
    #: The gains a live change may set.
    live_gains: ClassVar[tuple[str, ...]] = ('kp', 'ki', 'kv')

    def __init__(self, params: PivfParams | None = None, *, sample_time: float = 0.002) -> None:
        """Create the controller.

        Args:
            params: Gains; ``None`` for the defaults.
            sample_time: T [s] of the integral.

        Raises:
            ParameterError: On a non-positive sample time.
        """
        self.params = params or PivfParams()
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            msg = f'must be positive and finite, got {sample_time}'
            raise ParameterError('pivf.sample_time', msg)
        self.sample_time = sample_time
        self.reset()

    @property
    def integral(self) -> float:
        """Current ∫(θd − θ) dt [rad·s]."""
        return self._integral

    def reset(self) -> None:
        """Zero the integral."""
        self._integral = 0.0

    def retune(self, params: PivfParams) -> None:
        """Use ``params`` from the next :meth:`update` on, keeping the integral.

        The caller checks the change (:class:`~barrel_ros.core.control.tuning.LiveTuning`);
        call it between samples only.
        """
        self.params = params

    def update(self, ref: Reference, sample: ControlSample) -> ControlOutput:
        """Compute the valve command for one sample.

        Args:
            ref: Reference; only position and velocity are used.
            sample: The sample; only its measured angle y [rad] is used.

        Returns:
            The saturated command (``s`` is NaN) and the integral.

        Raises:
            SignalError: If an input is NaN or infinite.
        """
        p = self.params
        theta = sample.angle
        e = ref.position - theta
        ff = (p.kv if ref.velocity >= 0.0 else p.kv_descending) * ref.velocity
        if not (math.isfinite(e) and math.isfinite(ff)):
            msg = f'PIVF input is not finite (θd={ref.position}, θ={theta}, ẋd={ref.velocity})'
            raise SignalError(msg)
        trial = self._integral + self.sample_time * e
        u = p.kp * e + p.ki * trial + ff
        if not (math.isfinite(u) and math.isfinite(trial)):
            msg = (f'PIVF output is not finite (u={u}) for e={e:.3g}: an impossible reference '
                   'or angle; the integral is kept')
            raise SignalError(msg)
        if (u > p.u_max and e > 0.0) or (u < -p.u_max and e < 0.0):
            u = p.kp * e + p.ki * self._integral + ff
        else:
            self._integral = trial
        tracking = theta - ref.position
        if u > p.u_max:
            return ControlOutput(p.u_max, math.nan, True, u, self._integral, tracking)
        if u < -p.u_max:
            return ControlOutput(-p.u_max, math.nan, True, u, self._integral, tracking)
        return ControlOutput(u, math.nan, False, u, self._integral, tracking)
