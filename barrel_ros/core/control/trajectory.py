"""Reference trajectories with analytic derivatives up to jerk.

Every trajectory returns a :class:`Reference` (position [rad], velocity [rad/s], acceleration
[rad/s²], jerk [rad/s³]) from :meth:`Trajectory.sample`. The sliding-mode controller feeds
forward the jerk, so every reference here is C³ (position, velocity, acceleration and jerk are
continuous), including at the start.

Kinds (built with :func:`make_trajectory`):

* ``'ptp'`` — point to point: hold at ``start`` for ``settle``, septic move to ``target`` in
  ``move_time``, hold ``dwell``, septic move back to ``start`` in ``return_time``, hold
  ``final_dwell``. So a run has ascending move, hold, descending move, hold (for target > start).
* ``'sine'`` — the paper's 36° + 6° sin(0.5πt).
* ``'multisine'`` — the paper's 36° + 6°(sin 0.5πt + cos 0.6πt + sin 0.2πt).
* ``'excitation'`` — for identification (``identify``): a slow sweep over most of the range
  plus a multi-sine whose amplitude steps through several levels, so a run moves both ways,
  slowly and fast, with small and large amplitudes: xd = offset + A_s·sin(ω_s·t) + e(t)·Σ
  Aᵢ·sin(ωᵢt + φᵢ), the envelope e(t) holding each of ``levels`` for ``level_time`` and
  moving to the next with the septic σ over ``ramp_time`` (so xd stays C³). Its defaults stay
  within the rig's range, 30°/s and the largest jerk of the other kinds' defaults (so the
  presets' jerk bound, taken over every kind, does not change).

Moves use the septic smoothstep σ(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (τ ∈ [0, 1]), whose first
three derivatives vanish at both ends, so jerk is continuous at the junctions.

**Blend-in.** The rig starts at rest at its own angle θ0, which is generally not where the
nominal reference f(t) starts, and the sines start with a velocity. For 0 ≤ t < Tb the reference
is the convex blend

    x(t) = θ0 + σ(t/Tb)·(f(t) − θ0),

with the same septic σ. Because σ(0) = 0 and σ', σ'', σ''' vanish at 0, x(0) = θ0 with zero
velocity, acceleration and jerk; because σ(1) = 1 and σ', σ'', σ''' vanish at 1, x and its
first three derivatives equal f's at t = Tb. By Leibniz' rule x⁽ⁿ⁾ = f⁽ⁿ⁾·σ + Σ C(n,j)·
σ⁽ʲ⁾/Tbʲ·(f − θ0)⁽ⁿ⁻ʲ⁾, all continuous. Since 0 ≤ σ ≤ 1 the blend stays between θ0 and f, so
range limits carry over. For t < 0 the reference is θ0 at rest; PTP holds its final value after
``duration``; the sines continue analytically.

Every trajectory is checked at construction against :class:`TrajectoryLimits` (angle range and
peak speed, sampled every 1 ms) and refused with :class:`~barrel_ros.core.errors.TrajectoryError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from barrel_ros.core.config import build_section, spec, vector_spec
from barrel_ros.core.errors import ParameterError, TrajectoryError

_DEG = math.pi / 180.0

#: Step of the construction-time feasibility scan [s].
CHECK_STEP = 0.001


@dataclass(frozen=True, slots=True)
class Reference:
    """Desired motion at one instant.

    Attributes:
        position: xd [rad].
        velocity: ẋd [rad/s].
        acceleration: ẍd [rad/s²].
        jerk: x‴d [rad/s³].
    """

    position: float
    velocity: float
    acceleration: float
    jerk: float


class Trajectory(Protocol):
    """What every reference generator provides."""

    @property
    def duration(self) -> float:
        """Intended run length [s]."""
        ...

    @property
    def initial_angle(self) -> float:
        """Angle at t = 0 [rad], where the reference starts at rest."""
        ...

    def sample(self, t: float) -> Reference:
        """Reference at time ``t`` [s] since the start of the run."""
        ...


@dataclass(frozen=True)
class TrajectoryLimits:
    """What the rig can follow; every trajectory is checked against it at construction.

    Attributes:
        min_angle: Lowest allowed reference angle [rad].
        max_angle: Highest allowed reference angle [rad].
        max_speed: Highest allowed |ẋd| [rad/s].
    """

    min_angle: float = spec(0.0, 'rad', (-math.pi, math.pi), 'paper', 'Lowest reference angle')
    max_angle: float = spec(75 * _DEG, 'rad', (-math.pi, math.pi), 'paper', 'Highest angle')
    max_speed: float = spec(
        30 * _DEG, 'rad/s', (1e-3, 10.0), 'estimate', 'Highest |ẋd| (pump limit ≈ 23.5°/s)'
    )

    def validate(self, prefix: str = 'limits') -> None:
        """Raise :class:`ParameterError` if ``min_angle`` ≥ ``max_angle``."""
        if self.min_angle >= self.max_angle:
            raise ParameterError(f'{prefix}.max_angle', 'must be greater than min_angle')


@dataclass(frozen=True)
class PtpParams:
    """Point-to-point run: hold, ascend, hold, descend, hold.

    Attributes:
        start: Angle held before the move and returned to [rad].
        target: Angle of the far end of the move [rad].
        settle: Hold at ``start`` before the first move [s] (the blend-in happens here).
        move_time: Duration of the move start → target [s].
        dwell: Hold at ``target`` [s].
        return_time: Duration of the move target → start [s].
        final_dwell: Hold at ``start`` after the return [s].
        blend_time: Blend-in time from the rig's initial angle [s].
    """

    start: float = spec(20 * _DEG, 'rad', (-math.pi, math.pi), 'plant_model.md §6', 'Start angle')
    target: float = spec(50 * _DEG, 'rad', (-math.pi, math.pi), 'plant_model.md §6', 'Target')
    settle: float = spec(2.0, 's', (0.0, 600.0), 'designed', 'Hold before the first move')
    move_time: float = spec(3.0, 's', (0.05, 600.0), 'plant_model.md §6', 'Move time out')
    dwell: float = spec(5.0, 's', (0.0, 600.0), 'designed', 'Hold at the target')
    return_time: float = spec(3.0, 's', (0.05, 600.0), 'plant_model.md §6', 'Move time back')
    final_dwell: float = spec(5.0, 's', (0.0, 600.0), 'designed', 'Hold after the return')
    blend_time: float = spec(1.5, 's', (0.0, 600.0), 'designed', 'Blend-in from rig angle')


@dataclass(frozen=True)
class SineParams:
    """Single sine xd = offset + amplitude·sin(ω·t + phase) (the paper's 36 + 6 sin 0.5πt deg).

    Attributes:
        offset: Mean angle [rad].
        amplitude: Amplitude [rad].
        omega: Angular frequency [rad/s] (YAML may give Hz).
        phase: Phase [rad].
        duration: Run length [s].
        blend_time: Blend-in time from the rig's initial angle [s].
    """

    offset: float = spec(36 * _DEG, 'rad', (-math.pi, math.pi), 'paper', 'Mean angle')
    amplitude: float = spec(6 * _DEG, 'rad', (0.0, math.pi), 'paper', 'Amplitude')
    omega: float = spec(0.5 * math.pi, 'rad/s', (0.0, 100.0), 'paper', 'Angular frequency')
    phase: float = spec(0.0, 'rad', (-2 * math.pi, 2 * math.pi), 'paper', 'Phase')
    duration: float = spec(20.0, 's', (0.01, 3600.0), 'paper', 'Run length')
    blend_time: float = spec(4.0, 's', (0.0, 600.0), 'designed', 'Blend-in (one period)')


@dataclass(frozen=True)
class MultiSineParams:
    """Sum of sines xd = offset + Σ amplitudeᵢ·sin(ωᵢ·t + phaseᵢ).

    The defaults are the paper's 36 + 6(sin 0.5πt + cos 0.6πt + sin 0.2πt) deg (cos = sin + π/2).

    Attributes:
        offset: Mean angle [rad].
        amplitudes: Amplitude of each component [rad].
        omegas: Angular frequency of each component [rad/s].
        phases: Phase of each component [rad].
        duration: Run length [s].
        blend_time: Blend-in time from the rig's initial angle [s].
    """

    offset: float = spec(36 * _DEG, 'rad', (-math.pi, math.pi), 'paper', 'Mean angle')
    amplitudes: tuple[float, ...] = vector_spec(
        (6 * _DEG, 6 * _DEG, 6 * _DEG), 'rad', (0.0, math.pi), 'paper', 'Component amplitudes'
    )
    omegas: tuple[float, ...] = vector_spec(
        (0.5 * math.pi, 0.6 * math.pi, 0.2 * math.pi), 'rad/s', (0.0, 100.0), 'paper',
        'Component angular frequencies',
    )
    phases: tuple[float, ...] = vector_spec(
        (0.0, 0.5 * math.pi, 0.0), 'rad', (-2 * math.pi, 2 * math.pi), 'paper', 'Component phases'
    )
    duration: float = spec(20.0, 's', (0.01, 3600.0), 'paper', 'Run length')
    blend_time: float = spec(4.0, 's', (0.0, 600.0), 'designed', 'Blend-in (one period)')

    def validate(self, prefix: str = 'multisine') -> None:
        """Raise :class:`ParameterError` unless the three component lists have equal length."""
        n = len(self.amplitudes)
        if len(self.omegas) != n or len(self.phases) != n:
            msg = f'amplitudes, omegas and phases need equal lengths (got {n}, '
            msg += f'{len(self.omegas)}, {len(self.phases)})'
            raise ParameterError(f'{prefix}.phases', msg)


@dataclass(frozen=True)
class ExcitationParams:
    """Identification excitation: sweep + multi-sine under a stepped envelope.

    xd = offset + sweep_amplitude·sin(sweep_omega·t) + e(t)·Σ amplitudesᵢ·sin(omegasᵢ·t +
    phasesᵢ); e(t) holds ``levels[i]`` (cyclically) from i·level_time on and moves to the
    next level with the septic step over the last ``ramp_time`` of each level.

    Attributes:
        offset: Mean angle [rad].
        sweep_amplitude: Amplitude of the slow sweep [rad].
        sweep_omega: Angular frequency of the sweep [rad/s].
        amplitudes: Multi-sine component amplitudes at envelope 1 [rad].
        omegas: Component angular frequencies [rad/s].
        phases: Component phases [rad].
        levels: Envelope levels, visited in turn [1].
        level_time: Time at each level, ramp included [s].
        ramp_time: Septic ramp from one level to the next [s].
        duration: Run length [s].
        blend_time: Blend-in time from the rig's initial angle [s].
    """

    offset: float = spec(37.5 * _DEG, 'rad', (-math.pi, math.pi), 'designed', 'Mean angle')
    sweep_amplitude: float = spec(22 * _DEG, 'rad', (0.0, math.pi), 'designed',
                                  'Slow sweep amplitude (covers most of the range)')
    sweep_omega: float = spec(2 * math.pi / 20.0, 'rad/s', (0.0, 100.0), 'designed',
                              'Slow sweep angular frequency (one period in 20 s)')
    amplitudes: tuple[float, ...] = vector_spec(
        (5 * _DEG, 3 * _DEG, 1.5 * _DEG), 'rad', (0.0, math.pi), 'designed',
        'Multi-sine component amplitudes at envelope level 1')
    omegas: tuple[float, ...] = vector_spec(
        (2 * math.pi * 0.12, 2 * math.pi * 0.23, 2 * math.pi * 0.37), 'rad/s', (0.0, 100.0),
        'designed', 'Multi-sine component angular frequencies (0.12, 0.23, 0.37 Hz)')
    phases: tuple[float, ...] = vector_spec(
        (0.0, 2.0, 4.5), 'rad', (-2 * math.pi, 2 * math.pi), 'designed',
        'Multi-sine component phases (spread: low crest factor)')
    levels: tuple[float, ...] = vector_spec(
        (0.35, 0.7, 1.0), '1', (0.0, 10.0), 'designed',
        'Envelope levels visited in turn (several amplitudes)')
    level_time: float = spec(5.0, 's', (0.1, 3600.0), 'designed', 'Time at each level')
    ramp_time: float = spec(2.0, 's', (0.05, 3600.0), 'designed',
                            'Septic ramp between levels (within level_time)')
    duration: float = spec(20.0, 's', (0.01, 3600.0), 'designed', 'Run length')
    blend_time: float = spec(4.0, 's', (0.0, 600.0), 'designed', 'Blend-in from rig angle')

    def validate(self, prefix: str = 'excitation') -> None:
        """Raise :class:`ParameterError` on unequal component lists, no level or a long ramp."""
        n = len(self.amplitudes)
        if len(self.omegas) != n or len(self.phases) != n:
            msg = f'amplitudes, omegas and phases need equal lengths (got {n}, '
            msg += f'{len(self.omegas)}, {len(self.phases)})'
            raise ParameterError(f'{prefix}.phases', msg)
        if not self.levels:
            raise ParameterError(f'{prefix}.levels', 'give at least one envelope level')
        if self.ramp_time > self.level_time:
            raise ParameterError(f'{prefix}.ramp_time', 'must not exceed level_time')


def septic(tau: float) -> tuple[float, float, float, float]:
    """Septic smoothstep σ(τ) and its first three derivatives with respect to τ.

    Args:
        tau: Normalized time; clipped to [0, 1].

    Returns:
        (σ, σ', σ'', σ''') — σ rises 0 → 1 with σ', σ'', σ''' zero at both ends.
    """
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    s = t2 * t2 * (35.0 + tau * (-84.0 + tau * (70.0 - 20.0 * tau)))
    ds = 140.0 * t3 * (1.0 - tau) ** 3
    dds = 420.0 * t2 * (1.0 + tau * (-4.0 + tau * (5.0 - 2.0 * tau)))
    ddds = 840.0 * tau * (1.0 + tau * (-6.0 + tau * (10.0 - 5.0 * tau)))
    return s, ds, dds, ddds


class _Blended:
    """Base class: applies the septic blend-in from the initial angle to a nominal f(t)."""

    def __init__(self, *, initial_angle: float, blend_time: float) -> None:
        self._theta0 = initial_angle
        self._blend = blend_time

    @property
    def initial_angle(self) -> float:
        """Angle at t = 0 [rad], where the reference starts at rest."""
        return self._theta0

    def _nominal(self, t: float) -> Reference:
        raise NotImplementedError

    def sample(self, t: float) -> Reference:
        """Reference at time ``t`` [s]; see the module docstring for t < 0 and the blend."""
        if t <= 0.0:
            return Reference(self._theta0, 0.0, 0.0, 0.0)
        f = self._nominal(t)
        if t >= self._blend:
            return f
        inv = 1.0 / self._blend
        s, ds, dds, ddds = septic(t * inv)
        ds *= inv
        dds *= inv * inv
        ddds *= inv * inv * inv
        g = f.position - self._theta0
        return Reference(
            self._theta0 + s * g,
            s * f.velocity + ds * g,
            s * f.acceleration + 2.0 * ds * f.velocity + dds * g,
            s * f.jerk + 3.0 * ds * f.acceleration + 3.0 * dds * f.velocity + ddds * g,
        )


class PointToPoint(_Blended):
    """Hold → septic ascent → hold → septic return → hold (see :class:`PtpParams`)."""

    def __init__(
        self,
        params: PtpParams,
        *,
        initial_angle: float | None = None,
        limits: TrajectoryLimits | None = None,
        check: bool = True,
    ) -> None:
        """Build and (unless ``check`` is false) check the trajectory.

        Args:
            params: Timing and angles.
            initial_angle: Rig angle at t = 0 [rad]; ``None`` means ``params.start``.
            limits: Feasibility limits; ``None`` means the defaults.
            check: Scan the whole trajectory against ``limits`` (false: the caller does,
                with :func:`check_trajectory`).

        Raises:
            TrajectoryError: If an angle or the peak speed is outside ``limits``.
        """
        theta0 = params.start if initial_angle is None else initial_angle
        super().__init__(initial_angle=theta0, blend_time=params.blend_time)
        self.params = params
        p = params
        self._t1 = p.settle
        self._t2 = self._t1 + p.move_time
        self._t3 = self._t2 + p.dwell
        self._t4 = self._t3 + p.return_time
        self._duration = self._t4 + p.final_dwell
        if check:
            check_trajectory(self, limits or TrajectoryLimits(), 'ptp')

    @property
    def duration(self) -> float:
        """Total run length [s]: settle + move + dwell + return + final dwell."""
        return self._duration

    def _nominal(self, t: float) -> Reference:
        p = self.params
        if self._t1 < t < self._t2:
            return _move(p.start, p.target, (t - self._t1) / p.move_time, p.move_time)
        if self._t3 < t < self._t4:
            return _move(p.target, p.start, (t - self._t3) / p.return_time, p.return_time)
        if self._t2 <= t <= self._t3:
            return Reference(p.target, 0.0, 0.0, 0.0)
        return Reference(p.start, 0.0, 0.0, 0.0)


def _move(a: float, b: float, tau: float, span: float) -> Reference:
    s, ds, dds, ddds = septic(tau)
    h = b - a
    return Reference(a + h * s, h * ds / span, h * dds / span**2, h * ddds / span**3)


class SumOfSines(_Blended):
    """xd = offset + Σ Aᵢ·sin(ωᵢt + φᵢ), blended in from the rig's initial angle."""

    def __init__(
        self,
        offset: float,
        components: tuple[tuple[float, float, float], ...],
        *,
        duration: float,
        blend_time: float,
        initial_angle: float | None = None,
        limits: TrajectoryLimits | None = None,
        name: str = 'sine',
        check: bool = True,
    ) -> None:
        """Build and (unless ``check`` is false) check the trajectory.

        Args:
            offset: Mean angle [rad].
            components: (amplitude [rad], ω [rad/s], phase [rad]) per sine.
            duration: Run length [s].
            blend_time: Blend-in time [s].
            initial_angle: Rig angle at t = 0 [rad]; ``None`` means the nominal f(0).
            limits: Feasibility limits; ``None`` means the defaults.
            name: Key used in error messages.
            check: Scan the whole trajectory against ``limits`` (false: the caller does,
                with :func:`check_trajectory`).

        Raises:
            TrajectoryError: If an angle or the peak speed is outside ``limits``.
        """
        self._offset = offset
        self._components = components
        self._duration = duration
        theta0 = self._nominal(0.0).position if initial_angle is None else initial_angle
        super().__init__(initial_angle=theta0, blend_time=blend_time)
        if check:
            check_trajectory(self, limits or TrajectoryLimits(), name)

    @property
    def duration(self) -> float:
        """Run length [s]."""
        return self._duration

    def _nominal(self, t: float) -> Reference:
        x, v, a, j = self._offset, 0.0, 0.0, 0.0
        for amp, w, ph in self._components:
            sn = amp * math.sin(w * t + ph)
            cs = amp * math.cos(w * t + ph)
            x += sn
            v += w * cs
            a -= w * w * sn
            j -= w * w * w * cs
        return Reference(x, v, a, j)


class Excitation(_Blended):
    """The identification excitation (see :class:`ExcitationParams`), blended in."""

    def __init__(
        self,
        params: ExcitationParams,
        *,
        initial_angle: float | None = None,
        limits: TrajectoryLimits | None = None,
        check: bool = True,
    ) -> None:
        """Build and (unless ``check`` is false) check the trajectory.

        Args:
            params: The excitation.
            initial_angle: Rig angle at t = 0 [rad]; ``None`` means the nominal f(0).
            limits: Feasibility limits; ``None`` means the defaults.
            check: Scan the whole trajectory against ``limits`` now.

        Raises:
            TrajectoryError: If an angle or the peak speed is outside ``limits``.
        """
        self.params = params
        theta0 = self._nominal(0.0).position if initial_angle is None else initial_angle
        super().__init__(initial_angle=theta0, blend_time=params.blend_time)
        if check:
            check_trajectory(self, limits or TrajectoryLimits(), 'excitation')

    @property
    def duration(self) -> float:
        """Run length [s]."""
        return self.params.duration

    def envelope(self, t: float) -> tuple[float, float, float, float]:
        """e(t) and its first three time derivatives."""
        p = self.params
        n = len(p.levels)
        i = max(0, math.floor(t / p.level_time))
        here = p.levels[i % n]
        ramp_start = (i + 1) * p.level_time - p.ramp_time
        if t < ramp_start:
            return here, 0.0, 0.0, 0.0
        step = p.levels[(i + 1) % n] - here
        inv = 1.0 / p.ramp_time
        s, ds, dds, ddds = septic((t - ramp_start) * inv)
        return here + step * s, step * ds * inv, step * dds * inv**2, step * ddds * inv**3

    def _nominal(self, t: float) -> Reference:
        p = self.params
        w = p.sweep_omega
        sw = p.sweep_amplitude * math.sin(w * t)
        cw = p.sweep_amplitude * math.cos(w * t)
        g = [0.0, 0.0, 0.0, 0.0]
        for amp, om, ph in zip(p.amplitudes, p.omegas, p.phases, strict=True):
            sn = amp * math.sin(om * t + ph)
            cs = amp * math.cos(om * t + ph)
            g[0] += sn
            g[1] += om * cs
            g[2] -= om * om * sn
            g[3] -= om * om * om * cs
        e = self.envelope(t)
        return Reference(
            p.offset + sw + e[0] * g[0],
            w * cw + e[1] * g[0] + e[0] * g[1],
            -w * w * sw + e[2] * g[0] + 2.0 * e[1] * g[1] + e[0] * g[2],
            -w * w * w * cw + e[3] * g[0] + 3.0 * e[2] * g[1] + 3.0 * e[1] * g[2]
            + e[0] * g[3],
        )


def check_trajectory(traj: Trajectory, limits: TrajectoryLimits, name: str, *,
                     start: float = 0.0, stop: float | None = None) -> None:
    """Scan ``traj`` every :data:`CHECK_STEP` over [start, stop] against ``limits``.

    The same grid whatever the span (``t = i·duration/n``), so checking a trajectory in pieces
    checks exactly the instants one full scan does.

    Args:
        traj: The trajectory.
        limits: Feasibility limits.
        name: Key used in error messages.
        start: First instant to check [s].
        stop: Last instant to check [s] (``None``: the end).

    Raises:
        TrajectoryError: Naming ``name``, the offending value in degrees and the limit.
    """
    lo, hi = limits.min_angle, limits.max_angle
    theta0 = traj.initial_angle
    if not lo <= theta0 <= hi:
        msg = (f'{name}: initial angle {theta0 / _DEG:.3f}° is outside the rig range '
               f'[{lo / _DEG:g}, {hi / _DEG:g}]°; move the rig into range first')
        raise TrajectoryError(msg)
    n = max(1, math.ceil(traj.duration / CHECK_STEP))
    fast: tuple[float, float] | None = None
    step = traj.duration / n
    first = max(0, math.ceil(start / step - 1e-9))
    last = n if stop is None else min(n, math.floor(stop / step + 1e-9))
    for i in range(first, last + 1):
        t = i * traj.duration / n
        ref = traj.sample(t)
        if not lo <= ref.position <= hi:
            msg = (f'{name}: reference reaches {ref.position / _DEG:.3f}° at t={t:.3f} s, '
                   f'outside the rig range [{lo / _DEG:g}, {hi / _DEG:g}]°; change the '
                   'target/offset/amplitude or the limits')
            raise TrajectoryError(msg)
        if fast is None and abs(ref.velocity) > limits.max_speed:
            fast = (t, abs(ref.velocity))
    if fast is not None:
        msg = (f'{name}: reference speed {fast[1] / _DEG:.2f}°/s at t={fast[0]:.3f} s '
               f'exceeds max_speed {limits.max_speed / _DEG:g}°/s; lengthen the move or '
               'blend time, or reduce the amplitude')
        raise TrajectoryError(msg)


def peak_values(traj: Trajectory, *, step: float = CHECK_STEP) -> Reference:
    """Largest |xd − θ0|, |ẋd|, |ẍd|, |x‴d| over [0, duration], sampled every ``step`` [s].

    Returns:
        A :class:`Reference` of peak magnitudes (position relative to the initial angle).
    """
    n = max(1, math.ceil(traj.duration / step))
    px = pv = pa = pj = 0.0
    for i in range(n + 1):
        ref = traj.sample(i * traj.duration / n)
        px = max(px, abs(ref.position - traj.initial_angle))
        pv = max(pv, abs(ref.velocity))
        pa = max(pa, abs(ref.acceleration))
        pj = max(pj, abs(ref.jerk))
    return Reference(px, pv, pa, pj)


#: Parameter class of each trajectory kind.
TRAJECTORY_KINDS: dict[str, type] = {
    'ptp': PtpParams,
    'sine': SineParams,
    'multisine': MultiSineParams,
    'excitation': ExcitationParams,
}

TrajectoryParams = PtpParams | SineParams | MultiSineParams | ExcitationParams


def make_trajectory(
    kind: str,
    params: Mapping[str, object] | TrajectoryParams | None = None,
    *,
    initial_angle: float | None = None,
    limits: TrajectoryLimits | Mapping[str, object] | None = None,
    check: bool = True,
) -> PointToPoint | SumOfSines | Excitation:
    """Build a trajectory of ``kind`` ('ptp', 'sine', 'multisine' or 'excitation').

    Args:
        kind: Trajectory kind.
        params: The kind's parameter dataclass, or a YAML mapping (labelled units allowed, for
            example ``{'target': {'value': 60, 'unit': 'deg'}}``), or ``None`` for defaults.
        initial_angle: Rig angle at t = 0 [rad] to blend in from; ``None`` starts at the
            reference's own start.
        limits: Feasibility limits (dataclass or mapping); ``None`` for the defaults.
        check: Scan the whole trajectory against the limits now (false: the caller checks it,
            in pieces, with :func:`check_trajectory` before using each piece).

    Returns:
        The trajectory.

    Raises:
        TrajectoryError: On an unknown kind or an infeasible trajectory.
        ParameterError: On an invalid parameter, naming its key.
    """
    cls = TRAJECTORY_KINDS.get(kind)
    if cls is None:
        msg = f'unknown trajectory kind {kind!r}; use one of {sorted(TRAJECTORY_KINDS)}'
        raise TrajectoryError(msg)
    if initial_angle is not None and not math.isfinite(initial_angle):
        raise TrajectoryError(f'{kind}: initial angle {initial_angle} is not finite')
    lim = limits if isinstance(limits, TrajectoryLimits) else build_section(
        TrajectoryLimits, limits, 'limits')
    built: object
    if params is None or isinstance(params, Mapping):
        built = build_section(cls, params, kind)
    elif isinstance(params, cls):
        built = params
    else:
        msg = f'{kind}: expected {cls.__name__} or a mapping, got {type(params).__name__}'
        raise TrajectoryError(msg)
    if isinstance(built, PtpParams):
        return PointToPoint(built, initial_angle=initial_angle, limits=lim, check=check)
    if isinstance(built, SineParams):
        return SumOfSines(
            built.offset, ((built.amplitude, built.omega, built.phase),),
            duration=built.duration, blend_time=built.blend_time,
            initial_angle=initial_angle, limits=lim, name=kind, check=check,
        )
    if isinstance(built, ExcitationParams):
        return Excitation(built, initial_angle=initial_angle, limits=lim, check=check)
    assert isinstance(built, MultiSineParams)
    comps = tuple(zip(built.amplitudes, built.omegas, built.phases, strict=True))
    return SumOfSines(
        built.offset, comps, duration=built.duration, blend_time=built.blend_time,
        initial_angle=initial_angle, limits=lim, name=kind, check=check,
    )
