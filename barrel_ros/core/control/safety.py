"""Safety supervision of the sensor stream, shared by the observer, the controller and the loop.

**Plausibility, not only finiteness.** A sensor sample is *invalid* when it is impossible for
this rig and these sensors (:class:`SampleLimits`, derived from the rig parameters and the
``safety.*`` margins):

* an encoder angle outside the mechanical range ``0 … linkage.angle_max`` widened by
  ``safety.angle_margin`` (an end-stop impact penetrates by far less);
* an angle step from the previous valid sample larger than the rig's top speed
  ``safety.max_rate`` allows in the samples between them, plus two encoder counts (one for the
  rounding of each sample);
* a port pressure below 0 Pa absolute, or above the transducer's full scale widened by
  ``safety.pressure_margin`` of full scale (a gauge transducer saturates at full scale);
* NaN or infinite values (of the sample, and of the estimate where one is checked).

:class:`StreamGuard` applies these checks sample by sample and follows the stream's continuity:
the stream is *broken* by an invalid sample, by an index that jumps more than
``stale_periods`` ahead or goes backwards (a stream break: another writer, a restarted rig), by
a silence of more than ``stale_periods`` periods, and a stale stream is seen by
:meth:`StreamGuard.is_stale`. The first valid sample after a break *restarts* the stream: the
observer never integrates an invalid sample; after invalid samples only (in sequence, at most
``stale_periods``) it goes on from its state over the skipped periods
(:attr:`StreamGuard.resume_periods`), else it re-initialises from the sample; the angle-step
check starts again from it.

:class:`CommandGate` is the controller's side of the same rule, used by the controller node
and by the offline loop alike (so ``simulate`` and the nodes agree): from a break until
``recovery_samples`` consecutive valid samples have passed, every sample gets 0 V; then the
integrators are zeroed and control resumes.

:func:`soft_limit` keeps the command from driving the barrel further past a soft angle limit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from barrel_ros.core.config import spec

if TYPE_CHECKING:
    from barrel_ros.core.rig.params import RigParameters



@dataclasses.dataclass(frozen=True)
class GuardParams:
    """Stream supervision (the ``safety.*`` parameters of the observer and controller).

    Attributes:
        stale_periods: A stream with no sample for this many sample periods is stale; an index
            jump larger than this is a stream break [samples].
        recovery_samples: Consecutive valid samples required before control resumes [samples].
        soft_min_angle: Soft lower angle limit: below it, commands that lower the barrel are
            replaced by 0 V [rad].
        soft_max_angle: Soft upper angle limit: above it, commands that raise the barrel are
            replaced by 0 V [rad].
        angle_margin: Margin beyond the mechanical range (0 … ``linkage.angle_max``) within
            which an encoder angle is still possible [rad].
        max_rate: The rig's top speed: an angle step larger than this allows between two
            samples (plus two encoder counts) is impossible [rad/s].
        pressure_margin: Margin above the pressure transducers' full scale, as a fraction of
            full scale, within which a reading is still possible [1].
        max_acceleration: Largest possible magnitude of an estimate's ξ̂3 and d̂ [rad/s²]; an
            estimate's ξ̂1 must be a possible angle and |ξ̂2| at most 1.5 ``max_rate``.
    """

    stale_periods: int = spec(25, 'samples', (2, 10000), 'designed',
                              'No sample for this many periods, or an index jump larger than '
                              'this: the stream broke', integer=True)
    recovery_samples: int = spec(5, 'samples', (1, 100000), 'designed',
                                 'Consecutive valid samples before control resumes',
                                 integer=True)
    soft_min_angle: float = spec(math.radians(1.0), 'rad', (0.0, 1.3), 'designed',
                                 'Soft lower angle limit (inside the 0° end stop)')
    soft_max_angle: float = spec(math.radians(74.0), 'rad', (0.02, 1.3089969389957472), 'designed',
                                 'Soft upper angle limit (inside the 75° end stop)')
    angle_margin: float = spec(math.radians(2.0), 'rad', (0.0, 0.5), 'designed',
                               'Encoder angles beyond the mechanical range 0…linkage.angle_max '
                               'by more than this are impossible')
    max_rate: float = spec(2.0, 'rad/s', (0.01, 100.0), 'estimate',
                           'Top speed of the rig (valve-flow limited: 1.23 rad/s measured on the '
                           'emulator at +10 V); a larger angle step per period is impossible')
    pressure_margin: float = spec(0.05, '1', (0.0, 1.0), 'designed',
                                  'Readings above the transducer full scale by more than this '
                                  'fraction of full scale are impossible')
    max_acceleration: float = spec(1000.0, 'rad/s^2', (1.0, 1e6), 'designed',
                                   'Largest possible |ξ̂3| and |d̂| of an estimate (full '
                                   'pressure on the cylinder gives about 30 rad/s²)')


@dataclasses.dataclass(frozen=True)
class SampleLimits:
    """What a possible sensor sample looks like for one rig and its sensors (SI, gauge Pa).

    Attributes:
        min_angle: Lowest possible encoder angle [rad].
        max_angle: Highest possible encoder angle [rad].
        max_step: Largest possible angle change per sample period [rad].
        step_slack: Added to every step bound: two encoder counts [rad].
        min_pressure: Lowest possible port pressure, 0 Pa absolute [Pa gauge].
        max_pressure: Highest possible port pressure [Pa gauge].
        max_velocity: Largest possible |ξ̂2| of an estimate [rad/s].
        max_acceleration: Largest possible |ξ̂3|, |d̂| of an estimate [rad/s²].
    """

    min_angle: float
    max_angle: float
    max_step: float
    step_slack: float
    min_pressure: float
    max_pressure: float
    max_velocity: float = math.inf
    max_acceleration: float = math.inf

    @classmethod
    def for_rig(cls, rig: RigParameters, guard: GuardParams | None = None) -> SampleLimits:
        """The limits of ``rig`` with the margins of ``guard`` (defaults if ``None``)."""
        g = guard or GuardParams()
        s = rig.sensors
        quantum = 2.0 * math.pi / (1 << s.encoder_bits)
        return cls(min_angle=-g.angle_margin,
                   max_angle=rig.linkage.angle_max + g.angle_margin,
                   max_step=g.max_rate * s.sample_period, step_slack=2.0 * quantum,
                   min_pressure=-rig.oil.atmospheric,
                   max_pressure=s.pressure_range * (1.0 + g.pressure_margin),
                   max_velocity=1.5 * g.max_rate, max_acceleration=g.max_acceleration)

    def check(self, angle: float, p1: float, p2: float) -> str:
        """``''`` if the sample is possible, else why not (one clause, degrees and MPa)."""
        if not (math.isfinite(angle) and math.isfinite(p1) and math.isfinite(p2)):
            return f'non-finite sample (angle={angle}, p1={p1}, p2={p2})'
        if not self.min_angle <= angle <= self.max_angle:
            return (f'impossible angle {_deg(angle)}° (possible: '
                    f'{math.degrees(self.min_angle):.2f}…{math.degrees(self.max_angle):.2f}°)')
        low, high = self.min_pressure, self.max_pressure
        if low <= p1 <= high and low <= p2 <= high:  # every sample: no loop, no tuples
            return ''
        name, p = ('p1', p1) if not low <= p1 <= high else ('p2', p2)
        return (f'impossible pressure {name} = {_mpa(p)} MPa gauge (possible: '
                f'{low / 1e6:.3f}…{high / 1e6:.3f} MPa)')

    def check_estimate(self, position: float, velocity: float, acceleration: float,
                       disturbance: float) -> str:
        """``''`` if an estimate (ξ̂1, ξ̂2, ξ̂3, d̂) is possible, else why not."""
        isfinite = math.isfinite
        if not (isfinite(position) and isfinite(velocity) and isfinite(acceleration)
                and isfinite(disturbance)):
            return f'non-finite estimate {(position, velocity, acceleration, disturbance)}'
        if not self.min_angle <= position <= self.max_angle:
            return f'impossible estimate: ξ̂1 = {_deg(position)}°'
        if abs(velocity) > self.max_velocity:
            return f'impossible estimate: ξ̂2 = {velocity:.4g} rad/s'
        if abs(acceleration) > self.max_acceleration or abs(disturbance) > self.max_acceleration:
            return f'impossible estimate: ξ̂3 = {acceleration:.4g}, d̂ = {disturbance:.4g} rad/s²'
        return ''

    def step_bound(self, samples: int) -> float:
        """Largest possible angle change over ``samples`` sample periods [rad]."""
        return self.max_step * samples + self.step_slack


def _deg(angle: float) -> str:
    return f'{math.degrees(angle):.4g}' if abs(angle) < 1e6 else f'{math.degrees(angle):.3e}'


def _mpa(p: float) -> str:
    return f'{p / 1e6:.4g}' if abs(p) < 1e12 else f'{p / 1e6:.3e}'


class Verdict:
    """What :meth:`StreamGuard.sample` concluded (plain flags, no allocation per sample)."""

    VALID = 'valid'
    INVALID = 'invalid'
    RESTART = 'restart'


class StreamGuard:
    """Track one sensor stream's plausibility and continuity.

    Args:
        stale_periods: Allowed silence / index jump [samples].
        sample_period: Ts [s].
        limits: Plausibility limits (``None``: finiteness only).

    Attributes:
        reason: Why the latest sample was invalid, or why the stream restarted ('' if valid).
        invalid_samples: Invalid samples so far.
        breaks: Stream breaks so far.
        resume_periods: At a restart after invalid samples only, in sequence, within
            ``stale_periods`` of the latest valid sample: the periods since it (the observer
            predicts over them and goes on, as over samples the stream lost); else 0 (the
            stream's continuity is lost: re-initialise).
    """

    def __init__(self, stale_periods: int, sample_period: float,
                 limits: SampleLimits | None = None) -> None:
        self.stale_periods = stale_periods
        self.sample_period = sample_period
        self.stale_after = stale_periods * sample_period
        self.limits = limits
        self.last_index: int | None = None
        self.last_arrival: float | None = None
        self._anchor_index = 0      # latest valid sample (the angle-step check's origin)
        self._anchor_angle = math.nan
        self.broken = True  # nothing received yet
        self._continuity_lost = True  # a break by silence, an index jump, or the start
        self.resume_periods = 0
        self.invalid_samples = 0
        self.breaks = 0
        self.reason = ''

    def sample(self, index: int, arrival: float, angle: float, p1: float, p2: float,
               *extra: float) -> str:
        """Classify sample ``index`` arriving at ``arrival`` [s, node clock].

        Args:
            index: Sample index k.
            arrival: Arrival time [s] (the sample time in lockstep and offline runs).
            angle: Encoder angle [rad].
            p1: Port A gauge pressure [Pa].
            p2: Port B gauge pressure [Pa].
            extra: The estimate (ξ̂1, ξ̂2, ξ̂3, d̂), for the controller: it must be possible
                (:meth:`SampleLimits.check_estimate`); other values must be finite.

        Returns:
            :attr:`Verdict.INVALID` for an impossible sample (the stream is then broken),
            :attr:`Verdict.RESTART` for the first valid sample after a break (or the very
            first), else :attr:`Verdict.VALID`.
        """
        last = self.last_index
        jump = last is not None and (index <= last or index - last > self.stale_periods)
        silence = (self.last_arrival is not None
                   and arrival - self.last_arrival > self.stale_after)
        self.last_index = index
        self.last_arrival = arrival
        if (jump or silence) and not self.broken:
            self._break()
        if jump or silence:
            self._continuity_lost = True
        self.resume_periods = 0
        reason = self._implausible(index, angle, p1, p2, extra)
        if reason:
            self.invalid_samples += 1
            if not self.broken:
                self._break()
            self.reason = reason
            return Verdict.INVALID
        gap = index - self._anchor_index
        self._anchor_index, self._anchor_angle = index, angle
        if self.broken:
            if not self._continuity_lost and 0 < gap <= self.stale_periods:
                self.resume_periods = gap
            self._continuity_lost = False
            self.broken = False
            self.reason = (f'index jumped from {last} to {index}' if jump else
                           'no sample for more than '
                           f'{self.stale_periods} periods' if silence else
                           'first valid sample' if last is None else 'after invalid samples')
            return Verdict.RESTART
        self.reason = ''
        return Verdict.VALID

    def _implausible(self, index: int, angle: float, p1: float, p2: float,
                     extra: tuple[float, ...]) -> str:
        lim = self.limits
        if lim is None:
            if not (math.isfinite(angle) and math.isfinite(p1) and math.isfinite(p2)):
                return f'non-finite sample (angle={angle}, p1={p1}, p2={p2})'
        else:
            reason = lim.check(angle, p1, p2)
            if reason:
                return reason
            if not self.broken:
                samples = max(index - self._anchor_index, 1)
                step = angle - self._anchor_angle
                if abs(step) > lim.step_bound(samples):
                    return (f'impossible angle step of {_deg(step)}° in {samples} sample(s) '
                            f'(the rig moves at most {_deg(lim.step_bound(samples))}°)')
        if lim is not None and len(extra) == 4:
            return lim.check_estimate(*extra)
        for v in extra:
            if not math.isfinite(v):
                return f'non-finite estimate {extra}'
        return ''

    def _break(self) -> None:
        self.breaks += 1
        self.broken = True

    def is_stale(self, now: float) -> bool:
        """Whether no sample arrived for ``stale_periods`` periods by ``now``; marks a break."""
        if self.last_arrival is None:
            return False
        stale = now - self.last_arrival > self.stale_after
        if stale and not self.broken:
            self._break()
        return stale


class Gate:
    """What :meth:`CommandGate.sample` decided beyond command / no command."""

    NONE = ''
    FAULT = 'fault'
    RECOVERING = 'recovering'
    RECOVERED = 'recovered'


class CommandGate:
    """The controller's safety rule: whether sample k may be controlled, or gets 0 V.

    From a fault — an invalid sample, a stream break after control started, a stale stream —
    every sample gets 0 V until ``recovery_samples`` consecutive valid samples have passed;
    then control resumes (the caller zeroes the controller's integrators on
    :attr:`Gate.FAULT` and :attr:`Gate.RECOVERED`). Before the first sample nothing is a
    fault: the first valid sample starts control.

    Args:
        guard: The stream guard (plausibility limits and continuity).
        recovery_samples: Consecutive valid samples before control resumes.

    Attributes:
        faulted: Not controlling: every sample gets 0 V.
        started: Control has started (a first command was allowed).
        valid_run: Consecutive valid samples so far.
        faults: Faults so far.
        event: What the latest call decided (:class:`Gate`).
        message: One line for /diagnostics and the log, for a non-empty :attr:`event`.
    """

    def __init__(self, guard: StreamGuard, recovery_samples: int) -> None:
        self.guard = guard
        self.recovery_samples = recovery_samples
        self.faulted = False
        self.started = False
        self.valid_run = 0
        self.faults = 0
        self.event = Gate.NONE
        self.message = ''

    def sample(self, index: int, arrival: float, angle: float, p1: float, p2: float,
               *estimate: float) -> bool:
        """Whether sample ``index`` may be controlled (``False``: command 0 V).

        Args:
            index: Sample index k.
            arrival: Arrival time [s] (the sample time in lockstep and offline runs).
            angle: Encoder angle [rad].
            p1: Port A gauge pressure [Pa].
            p2: Port B gauge pressure [Pa].
            estimate: The observer's estimate of this sample (must be finite).
        """
        self.event = Gate.NONE
        verdict = self.guard.sample(index, arrival, angle, p1, p2, *estimate)
        if verdict == Verdict.INVALID:
            self._fault(f'sample {index}: {self.guard.reason}: 0 V')
            return False
        if verdict == Verdict.RESTART:
            if self.started and not self.faulted:
                self._fault(f'sample {index}: the stream broke ({self.guard.reason}): 0 V, '
                            're-initialising')
            self.valid_run = 1
        else:
            self.valid_run += 1
        if self.faulted:
            if self.valid_run >= self.recovery_samples:
                self.faulted = False
                self.event = Gate.RECOVERED
                self.message = (f'recovered at sample {index} after {self.valid_run} valid '
                                'samples: control resumed (integrators zeroed)')
                return True
            if self.event == Gate.NONE:
                self.event = Gate.RECOVERING
                self.message = (f'not controlling: recovering, {self.valid_run}/'
                                f'{self.recovery_samples} valid samples, commanding 0 V')
            return False
        self.started = True
        return True

    def stale(self, now: float) -> bool:
        """Real time: whether the stream is stale at ``now`` [s]; a fault once control started."""
        if not self.guard.is_stale(now):
            return False
        if self.started and not self.faulted:
            self._fault(f'no sensor sample for {self.guard.stale_periods} periods (last: '
                        f'sample {self.guard.last_index}): 0 V')
        return True

    def _fault(self, message: str) -> None:
        if not self.faulted:
            self.faults += 1
        self.faulted = True
        self.valid_run = 0
        self.event = Gate.FAULT
        self.message = message


def soft_limit(u: float, angle: float, low: float, high: float) -> tuple[float, bool]:
    """Replace a command that drives the barrel beyond a soft limit by 0 V.

    +u raises the barrel. Returns the command and whether it was limited.
    """
    if angle >= high and u > 0.0:
        return 0.0, True
    if angle <= low and u < 0.0:
        return 0.0, True
    return u, False
