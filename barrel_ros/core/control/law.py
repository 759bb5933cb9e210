"""The one interface of a controller: what the offline loop and the controller node both call.

A controller takes the reference and the :class:`ControlSample` of sample k and returns a
:class:`ControlOutput`: the saturated valve command and the internals the suite records
(``/barrel/controller/state``: u, s, the error integral, the saturation flag). Neither the loop
(:mod:`barrel_ros.core.loop`) nor the node (:mod:`barrel_ros.nodes.controller_node`) knows which
law it runs: they build it with :meth:`~barrel_ros.core.control.presets.ControllerPreset.
make_controller`, reset it when the command gate faults or recovers, and retune it with a live
change of its section (``smc.*``, ``pivf.*``). A third law is one new module implementing
:class:`Controller`, one entry in :data:`~barrel_ros.core.control.presets.CONTROLLER_TYPES`
and its section of a preset.

:class:`ControlSample` is exactly what ``/barrel/estimate`` carries (the observer's estimate
together with the measured sample it came from), so the node hands the message's values over
as they are and the offline loop builds the same from the observer's output and the plant's
measurement: both feed the law the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

from barrel_ros.core.control.trajectory import Reference


@dataclass(frozen=True, slots=True)
class ControlSample:
    """What sample k gives a controller: the observer's estimate and the measured sample.

    The fields, in order, are ``/barrel/estimate``'s (``contract.ESTIMATE``).

    Attributes:
        position: ξ̂1, the estimated angle [rad].
        velocity: ξ̂2, the estimated angular velocity [rad/s] (clamped by the observer).
        acceleration: ξ̂3 = b_k + d̂, the estimated angular acceleration [rad/s²] (clamped).
        disturbance: d̂, the estimated lumped disturbance [rad/s²].
        angle: The measured (encoder) angle y [rad].
        pressure_a: Port A gauge pressure as sensed [Pa].
        pressure_b: Port B gauge pressure as sensed [Pa].
    """

    position: float
    velocity: float
    acceleration: float
    disturbance: float
    angle: float
    pressure_a: float
    pressure_b: float


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One controller output: the command and the internals the suite records.

    Attributes:
        u: Saturated valve command [V] (+u raises the barrel).
        s: Sliding variable [rad/s²] (NaN for a law without one, for example PIVF).
        saturated: Whether the command was clipped to ±u_max.
        unsaturated: Command before clipping [V].
        integral: The law's error integral after this sample [rad·s].
        tracking_error: θ − θd, the sample's measured (encoder) angle minus its reference
            angle [rad], whatever error the law itself works on (the SMC's is ξ̂1 − xd, the
            PIVF's θd − θ); NaN on a sample no law computed.
    """

    u: float
    s: float
    saturated: bool
    unsaturated: float
    integral: float
    tracking_error: float

    @classmethod
    def zero(cls, integral: float = 0.0) -> ControlOutput:
        """0 V without control (a gated sample): no sliding variable, ``integral`` kept."""
        return cls(0.0, math.nan, False, 0.0, integral, math.nan)


class Controller(Protocol):
    """A control law as the loop and the node use it (see the module docstring).

    Attributes:
        name: The law's name and parameter section (``smc``, ``pivf``).
        live_gains: The fields of its section that may change during a run.
        params: Its current parameters (a frozen dataclass of its section).
    """

    name: ClassVar[str]
    live_gains: ClassVar[tuple[str, ...]]
    params: Any

    @property
    def integral(self) -> float:
        """The current error integral [rad·s]."""

    def update(self, ref: Reference, sample: ControlSample) -> ControlOutput:
        """The valve command for one sample (raises ``SignalError`` on non-finite inputs)."""

    def reset(self) -> None:
        """Forget the past: zero the integral and any internal mode (after a fault)."""

    def retune(self, params: Any) -> None:
        """Use ``params`` (checked by the caller) from the next :meth:`update` on."""
