"""Sliding-mode position controller (paper eqs. 16 and 32, corrected).

Errors (paper eq. 14; note the sign): e = ξ̂1 − xd, ė = ξ̂2 − ẋd, ë = ξ̂3 − ẍd, all SI.
Integral I = ∫e dt [rad·s] (forward Euler, I += T·e).

Sliding variable (eq. 16) [rad/s²]::

    s = k0·I + k1·e + k2·ė + ë

On s = 0 the integrated error obeys p³ + k2·p² + k1·p + k0, which must be Hurwitz (Routh:
all positive and k2·k1 > k0); the constructor refuses other gains unless told otherwise.

Control law (eq. 32 with the OCR'd "(1+η)" read as the switching gain Δ+η = ksw, sign(s)
replaced by the boundary layer s/(|s|+ε), and the optional compensation c_v·ξ̂2 of the nominal
hydraulic-stiffness term of d, control_design.md §3) [V]::

    u = [−k0·e − k1·ė − k2·ë + φ20·(P1 − P2) + x‴d + c_v·ξ̂2 − ks·s − ksw·s/(|s| + ε)] / φ10

then saturated to ±u_max. Anti-windup by conditional integration: while u is saturated, the
integral step is discarded if it would drive u further into the same limit. +u extends the
cylinder and raises the barrel; a barrel below the reference (e < 0) therefore gives u > 0.

**Holds** (the tuned preset; ``hold_scale`` < 1): once the reference has been at rest
(ẋd = ẍd = x‴d = 0) for ``hold_delay``, the reaching gains become hold_scale·ks and
hold_scale·ksw until it moves again. Why: in a hold the 14-bit encoder is not white noise but a
one-count step (0.022°) whenever the barrel creeps over, or sits on, a count edge; through the
ESO each step rings as ξ̂2 ≈ 0.5°/s, ξ̂3 ≈ ±20°/s², so s jumps by ~1 rad/s², three times the
boundary layer ε, and the reaching loop (rate ks + ksw/ε = 80 1/s ≈ 12.7 Hz, twice the ESO's
ω0 and behind its lag, the 30 Hz pressure filter's and the command delay) rings at ~12 Hz, which
moves the barrel over the next count: a 2–4 count limit cycle (the tuned preset's 11.7 Hz
hunting). Scaling the reaching gains down moves the loop well below the ESO's bandwidth; the
surface (and so the integral action that holds the load) is unchanged. The gains ramp to
hold_scale over ``hold_ramp`` (0: a step); at each change the integral is reset so that the
reaching term, and so u, is continuous (bumpless transfer).

**Quiet hold stage** (``quiet_scale`` < 1): stage 1 still cycles between two counts (the
reference lies between counts, so e is never 0 and the integral always ramps, ~0.3 V/s per
count), and at rest the rod-side pressure follows the *level* of u at ~10 MPa/V: a port-B ripple
≤ 0.1 MPa needs u steady to ~0.01 V. So once stage 1 has run ``quiet_delay`` and |e| is inside
``quiet_dead_zone`` (half a count), a quiet stage takes over until the reference moves: a dead
zone on e (the two counts either side of the reference give ~no error), no rate terms (ė, ë and
c_v·ξ̂2 carry the ESO's ringing at each count step), reaching gains ×quiet_scale. It starts from
the mean of the stage-1 command (low-pass ``quiet_entry_tau``, started from 0 V at the hold
entry), not from its instantaneous value, which is mid-cycle; the integral is reset so that u
starts there, and again so that u is continuous when the reference moves.

**Direction** (the tuned preset; ``phi10_descending`` > 0): the valve's flow into the rod side
(u < 0) moves the barrel ~2.7× slower per volt than into the cap side (the area ratio; the
model's (θ̇/u)↓/(θ̇/u)↑, as for the PIVF's ``kv_descending``), so one φ10 from the ascending side
makes the equivalent control ~2.7× too weak whenever the command is negative. While the
reference moves, u = N/φ10_descending for N < 0 and N/φ10 for N ≥ 0 (N the bracket above):
continuous in N, so no switching transient. In a rest of the reference the one φ10 is kept (the
hold command is a small negative voltage; a 2.7× gain there would raise the hold's loop gain);
at the change between rest and motion the integral is reset so that u is continuous.

Units: k0 [1/s³], k1 [1/s²], k2 [1/s], ks [1/s] are angle-free; ksw [rad/s³], ε [rad/s²],
φ10 [rad/(s³·V)], φ20 [rad/(s³·Pa)], c_v [1/s²].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from barrel_ros.core.config import spec
from barrel_ros.core.control.law import ControlOutput, ControlSample
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.errors import ParameterError, SignalError


@dataclass(frozen=True)
class SmcParams:
    """Gains of :class:`SlidingModeController` (defaults: the ``tuned`` rule on the default plant).

    Attributes:
        k0: Integral-error gain of the surface [1/s³].
        k1: Error gain of the surface [1/s²].
        k2: Error-rate gain of the surface [1/s].
        ks: Proportional reaching gain [1/s].
        ksw: Switching gain Δ+η [rad/s³].
        epsilon: Boundary-layer width ε of s/(|s|+ε) [rad/s²].
        phi10: Nominal input gain φ10 [rad/(s³·V)].
        phi20: Nominal leakage coefficient φ20 [rad/(s³·Pa)].
        cv: Velocity compensation c_v (≈ ω_h²) [1/s²]; 0 is paper-faithful.
        u_max: Valve command limit [V].
        hold_scale: Factor on ks and ksw in holds [1] (1 = no hold mode, the paper's law).
        hold_delay: Time the reference must have been at rest before the hold gains apply [s].
        hold_ramp: Time over which ks, ksw ramp from full to hold_scale at the hold entry [s]
            (0 = a step).
        quiet_scale: Factor on ks and ksw in the quiet hold stage [1] (1 = no quiet stage).
        quiet_delay: Time in the hold before the quiet stage may begin [s].
        quiet_dead_zone: Dead zone on e in the quiet stage, and the window |e| must be in for
            the stage to begin [rad].
        quiet_entry_tau: Time constant of the mean of the hold command (filtered from 0 V at the
            hold entry) that the quiet stage starts from [s].
        phi10_descending: Nominal input gain for a descending command (u < 0) while the
            reference moves [rad/(s³·V)]; 0 = φ10 in both directions (the paper's one gain).
    """

    k0: float = spec(8000.0, '1/s^3', (0.0, 1e9), 'designed: λ³, λ=20', 'Surface ∫e gain')
    k1: float = spec(1200.0, '1/s^2', (0.0, 1e7), 'designed: 3λ², λ=20', 'Surface e gain')
    k2: float = spec(60.0, '1/s', (0.0, 1e5), 'designed: 3λ, λ=20', 'Surface ė gain')
    ks: float = spec(30.0, '1/s', (0.0, 1e5), 'control_design.md §3', 'Reaching gain')
    ksw: float = spec(math.radians(1000), 'rad/s^3', (0.0, 1e6), 'control_design.md §3',
                      'Switching gain')
    epsilon: float = spec(
        math.radians(20), 'rad/s^2', (1e-9, 1e6), 'control_design.md §3', 'Boundary layer ε'
    )
    phi10: float = spec(
        132.0, 'rad/(s^3*V)', (1e-6, 1e9), 'nominal.phi10(37.5°)', 'Nominal input gain φ10'
    )
    phi20: float = spec(
        5.36e-7, 'rad/(s^3*Pa)', (0.0, 1.0), 'nominal.phi20(37.5°)', 'Nominal leakage φ20'
    )
    cv: float = spec(1084.0, '1/s^2', (0.0, 1e7), 'nominal ω_h²(37.5°)', 'Velocity compensation')
    u_max: float = spec(10.0, 'V', (0.01, 100.0), 'paper', 'Valve command limit')
    hold_scale: float = spec(1.0, '1', (0.01, 1.0), 'paper (no hold mode)',
                             'Factor on the reaching gains ks, ksw in holds')
    hold_delay: float = spec(1.0, 's', (0.0, 600.0), 'designed',
                             'Rest time of the reference before the hold gains apply')
    hold_ramp: float = spec(0.0, 's', (0.0, 60.0), 'designed (0 = a step)',
                            'Time over which ks, ksw ramp down to hold_scale at the hold entry')
    quiet_scale: float = spec(1.0, '1', (0.001, 1.0), 'paper (1 = no quiet stage)',
                              'Factor on ks, ksw in the quiet hold stage (1 = no quiet stage)')
    quiet_delay: float = spec(0.5, 's', (0.0, 600.0), 'designed',
                              'Time in the hold before the quiet stage may begin')
    quiet_dead_zone: float = spec(math.pi / 16384.0, 'rad', (0.0, 0.01),
                                  'designed: half a 14-bit count',
                                  'Dead zone on e in the quiet stage (also its entry window)')
    quiet_entry_tau: float = spec(0.6, 's', (0.001, 60.0), 'designed (hold study)',
                                  'Time constant of the hold command mean the quiet stage starts '
                                  'from')
    phi10_descending: float = spec(
        0.0, 'rad/(s^3*V)', (0.0, 1e9), 'paper (0 = φ10, one gain)',
        'Nominal input gain φ10 for u < 0 while the reference moves (0 = φ10)'
    )


def reaching(s: float, ks: float, ksw: float, epsilon: float) -> float:
    """The reaching term ks·s + ksw·s/(|s| + ε) [rad/s³] of the control law."""
    return ks * s + ksw * s / (abs(s) + epsilon)


def reaching_inverse(r: float, ks: float, ksw: float, epsilon: float) -> float:
    """The s [rad/s²] whose reaching term is ``r`` (ks > 0: the term is strictly monotonic)."""
    a = abs(r)
    c = ks * epsilon + ksw - a
    x = 2.0 * a * epsilon / (c + math.sqrt(c * c + 4.0 * ks * a * epsilon)) if a > 0.0 else 0.0
    return math.copysign(x, r)


def is_hurwitz(k0: float, k1: float, k2: float) -> bool:
    """Routh test of p³ + k2·p² + k1·p + k0: all coefficients positive and k2·k1 > k0."""
    return k0 > 0.0 and k1 > 0.0 and k2 > 0.0 and k2 * k1 > k0


def surface_roots(k0: float, k1: float, k2: float) -> npt.NDArray[np.complex128]:
    """Roots [1/s] of the surface polynomial p³ + k2·p² + k1·p + k0."""
    return np.asarray(np.roots([1.0, k2, k1, k0]), dtype=np.complex128)


def format_roots(roots: npt.NDArray[np.complex128]) -> str:
    """Render roots as ``'-6.67e-04, 2.83e-04±1.225e-01j'`` (conjugate pairs once)."""
    parts: list[str] = []
    for r in sorted(roots, key=lambda c: (c.real, -c.imag)):
        if abs(r.imag) < 1e-5 * max(1.0, abs(r)):  # repeated real roots split numerically
            parts.append(f'{r.real:.3g}')
        elif r.imag > 0:
            parts.append(f'{r.real:.3g}±{r.imag:.4g}j')
    return ', '.join(parts)


class SlidingModeController:
    """Observer-based SMC (see the module docstring). ``update`` is plain float math.

    A :class:`~barrel_ros.core.control.law.Controller`: it uses the estimate (ξ̂1, ξ̂2, ξ̂3) and
    the port pressures of the sample.
    """

    name: ClassVar[str] = 'smc'
    #: The gains a live change may set (the surface, the reaching law and the model terms).
    live_gains: ClassVar[tuple[str, ...]] = (
        'k0', 'k1', 'k2', 'ks', 'ksw', 'epsilon', 'phi10', 'phi20', 'cv')

    def __init__(
        self,
        params: SmcParams | None = None,
        *,
        sample_time: float = 0.002,
        allow_non_hurwitz: bool = False,
    ) -> None:
        """Create the controller.

        Args:
            params: Gains; ``None`` for the defaults.
            sample_time: T [s] of the integral.
            allow_non_hurwitz: Accept a non-Hurwitz surface polynomial (the ``paper`` preset).

        Raises:
            ParameterError: On a non-positive sample time, or non-Hurwitz k0, k1, k2 unless
                allowed.
        """
        self.params = params or SmcParams()
        if not (math.isfinite(sample_time) and sample_time > 0.0):
            msg = f'must be positive and finite, got {sample_time}'
            raise ParameterError('smc.sample_time', msg)
        p = self.params
        if not allow_non_hurwitz and not is_hurwitz(p.k0, p.k1, p.k2):
            roots = format_roots(surface_roots(p.k0, p.k1, p.k2))
            msg = (f'p³ + k2·p² + k1·p + k0 is not Hurwitz (need k0, k1, k2 > 0 and k2·k1 > k0; '
                   f'k2·k1 = {p.k2 * p.k1:.4g}, k0 = {p.k0:.4g}; roots {roots}); fix smc.k0, '
                   'smc.k1, smc.k2 or pass allow_non_hurwitz=True')
            raise ParameterError('smc.k0', msg)
        self.sample_time = sample_time
        self._set_inverse_gains()
        self.reset()

    @property
    def integral(self) -> float:
        """Current ∫e dt [rad·s]."""
        return self._integral

    @property
    def holding(self) -> bool:
        """Whether a hold stage (``hold_scale`` or ``quiet_scale``) is in use."""
        return self._stage > 0

    @property
    def quiet(self) -> bool:
        """Whether the quiet hold stage (``quiet_scale``, dead zone, no rate terms) is in use."""
        return self._stage == 2

    def reset(self) -> None:
        """Zero the integral and leave the hold mode."""
        self._integral = 0.0
        self._rest = 0
        self._stage = 0
        self._scale = 1.0
        self._mean = 0.0
        self._moving = False

    def retune(self, params: SmcParams) -> None:
        """Use ``params`` from the next :meth:`update` on, keeping the integral.

        The caller checks the change (:class:`~barrel_ros.core.control.tuning.LiveTuning`:
        ranges, Hurwitz surface, loop-gain bound); call it between samples only.
        """
        self.params = params
        self._set_inverse_gains()

    def _set_inverse_gains(self) -> None:
        p = self.params
        self._inv_phi10 = 1.0 / p.phi10
        self._inv_phi10_descending = 1.0 / p.phi10_descending if p.phi10_descending > 0.0 \
            else self._inv_phi10

    def _gains(self, stage: int) -> tuple[float, float]:
        p = self.params
        scale = (1.0, self._scale, p.quiet_scale)[stage]
        return p.ks * scale, p.ksw * scale

    def _terms(
        self, stage: int, e: float, ed: float, edd: float, ff_static: float, ff_velocity: float
    ) -> tuple[float, float, float, float]:
        """The law's (e, ė, ë, feedforward) in ``stage``.

        The quiet stage has a dead zone on e and no rate terms (ė, ë, c_v·ξ̂2), whose ESO
        ringing at each encoder-count step kicked u.
        """
        if stage != 2:
            return e, ed, edd, ff_static + ff_velocity
        w = self.params.quiet_dead_zone
        return (e - w if e > w else e + w if e < -w else 0.0), 0.0, 0.0, ff_static

    def _law(
        self, e: float, ed: float, edd: float, integral: float, ff: float
    ) -> tuple[float, float]:
        p = self.params
        ks, ksw = self._gains(self._stage)
        s = p.k0 * integral + p.k1 * e + p.k2 * ed + edd
        num = ff - p.k0 * e - p.k1 * ed - p.k2 * edd - ks * s - ksw * s / (abs(s) + p.epsilon)
        if self._moving and num < 0.0 and p.phi10_descending > 0.0:
            return num * self._inv_phi10_descending, s
        return num * self._inv_phi10, s

    def _transfer(self, u: float, e: float, ed: float, edd: float, ff: float) -> None:
        """Set the integral so that the law in the current state gives ``u`` (bumpless)."""
        p = self.params
        if not (p.k0 > 0.0 and p.ks > 0.0):
            return
        phi = p.phi10_descending if self._moving and u < 0.0 and p.phi10_descending > 0.0 \
            else p.phi10
        r = ff - p.k0 * e - p.k1 * ed - p.k2 * edd - phi * u
        target = reaching_inverse(r, *self._gains(self._stage), p.epsilon)
        self._integral = (target - p.k1 * e - p.k2 * ed - edd) / p.k0

    def _direction(self, ref: Reference, e: float, ed: float, edd: float, ff: float) -> None:
        """Allow φ10_descending while the reference moves; keep u continuous (bumpless)."""
        moving = not (ref.velocity == 0.0 and ref.acceleration == 0.0 and ref.jerk == 0.0)
        if moving == self._moving:
            return
        u_old, _ = self._law(e, ed, edd, self._integral, ff)
        self._moving = moving
        if self.params.phi10_descending > 0.0:
            self._transfer(u_old, e, ed, edd, ff)

    def _switch(
        self, ref: Reference, e: float, ed: float, edd: float, ff_static: float,
        ff_velocity: float,
    ) -> None:
        """Enter, ramp, or leave the hold stages; keep u continuous (bumpless)."""
        p = self.params
        t = self.sample_time
        rest = ref.velocity == 0.0 and ref.acceleration == 0.0 and ref.jerk == 0.0
        self._rest = self._rest + 1 if rest else 0
        stage = int(p.hold_scale < 1.0 and rest and self._rest * t >= p.hold_delay)
        if (stage and p.quiet_scale < 1.0 and self._rest * t >= p.hold_delay + p.quiet_delay
                and (self._stage == 2 or abs(e) <= p.quiet_dead_zone)):
            stage = 2
        if stage == 1:
            if self._stage != 1:
                self._scale = 1.0
            held = self._rest * t - p.hold_delay
            frac = min(1.0, held / p.hold_ramp) if p.hold_ramp > 0.0 else 1.0
            scale = 1.0 - (1.0 - p.hold_scale) * frac
            if scale != self._scale and p.k0 > 0.0 and p.ks > 0.0:
                # the reaching term continuous across the gain change
                s = p.k0 * self._integral + p.k1 * e + p.k2 * ed + edd
                r = reaching(s, p.ks * self._scale, p.ksw * self._scale, p.epsilon)
                target = reaching_inverse(r, p.ks * scale, p.ksw * scale, p.epsilon)
                self._integral += (target - s) / p.k0
            self._scale = scale
            if self._stage != 1:
                self._stage = 1
                self._mean = 0.0
                return
        if stage == self._stage:
            return
        if stage == 2:
            u_old = self._mean
        else:
            te, ted, tedd, tff = self._terms(self._stage, e, ed, edd, ff_static, ff_velocity)
            u_old, _ = self._law(te, ted, tedd, self._integral, tff)
        self._stage = stage
        self._transfer(u_old, *self._terms(stage, e, ed, edd, ff_static, ff_velocity))

    def update(self, ref: Reference, sample: ControlSample) -> ControlOutput:
        """Compute the valve command for one sample.

        Args:
            ref: Reference (xd, ẋd, ẍd, x‴d) [rad, rad/s, rad/s², rad/s³].
            sample: The estimate (ξ̂1, ξ̂2, ξ̂3 are used) and the port pressures P1, P2 [Pa].

        Returns:
            The saturated command, the sliding variable, the saturation flag and the integral.

        Raises:
            SignalError: If an input is NaN or infinite, or the command would not be finite
                (then nothing is stored).
        """
        tracking = sample.angle - ref.position
        e = sample.position - ref.position
        ed = sample.velocity - ref.velocity
        edd = sample.acceleration - ref.acceleration
        p = self.params
        ff_static = p.phi20 * (sample.pressure_a - sample.pressure_b) + ref.jerk
        ff_velocity = p.cv * sample.velocity
        ff = ff_static + ff_velocity
        if not (math.isfinite(e) and math.isfinite(ed) and math.isfinite(edd)
                and math.isfinite(ff)):
            msg = (f'SMC input is not finite (e={e}, ė={ed}, ë={edd}, feedforward={ff}); '
                   'check the reference, the estimate and the pressures')
            raise SignalError(msg)
        self._switch(ref, e, ed, edd, ff_static, ff_velocity)
        e, ed, edd, ff = self._terms(self._stage, e, ed, edd, ff_static, ff_velocity)
        self._direction(ref, e, ed, edd, ff)
        trial = self._integral + self.sample_time * e
        u, s = self._law(e, ed, edd, trial, ff)
        if not (math.isfinite(u) and math.isfinite(s) and math.isfinite(trial)):
            msg = (f'SMC output is not finite (u={u}, s={s}) for e={e:.3g}, ė={ed:.3g}, '
                   f'ë={edd:.3g}: an impossible estimate or reference; the integral is kept')
            raise SignalError(msg)
        umax = p.u_max
        # ∂u/∂I ≤ 0, so the integral step T·e moves u by the sign of −e.
        if (u > umax and e < 0.0) or (u < -umax and e > 0.0):
            u, s = self._law(e, ed, edd, self._integral, ff)
        else:
            self._integral = trial
        if self._stage == 1 and p.quiet_scale < 1.0:
            gain = self.sample_time / p.quiet_entry_tau
            self._mean += gain * (max(-umax, min(umax, u)) - self._mean)
        if u > umax:
            return ControlOutput(umax, s, True, u, self._integral, tracking)
        if u < -umax:
            return ControlOutput(-umax, s, True, u, self._integral, tracking)
        return ControlOutput(u, s, False, u, self._integral, tracking)
