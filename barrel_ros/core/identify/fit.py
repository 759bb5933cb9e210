"""Fit rig parameters to a bag: multiple shooting, least squares, intervals, identifiability.

**Problem.** The bag's rows are cut into windows (:mod:`barrel_ros.core.identify.resimulate`):
the first ``1 − validation_share`` of them are fitted, the rest held out. The unknowns are the
chosen rig parameters, the two pressure sensor offsets, and four initial-state corrections per
fitted window; the residuals are re-simulated minus measured encoder angle and port pressures
on every compared row, each divided by its channel's measurement noise (the encoder's
quantisation, quantum/√12; the pressure sensors' white noise, ``sensors.pressure_noise``·FS).
:func:`scipy.optimize.least_squares` (trust region reflective) solves it within the bounds of
each parameter's valid range, on unknowns scaled to order 1
(:mod:`barrel_ros.core.identify.parameters`). The Jacobian is by forward differences, one
re-simulation per parameter, and four for all the windows' corrections at once (each window's
corrections act on its own window only, but for the supply they carry over).

**Intervals.** The covariance is the sandwich (JᵀJ)⁻¹·B·(JᵀJ)⁻¹ with B = Σ_c τ_c·s_c²·J_cᵀJ_c over
the three channels c: s_c² is the channel's residual variance at the solution and τ_c its
integrated autocorrelation time [samples] (1 + 2 Σ ρ_k up to the first lag below 0.05): the
residuals are correlated (the encoder's quantisation error is a slowly varying function of
the angle, pressure residuals carry unmodelled dynamics), so each channel counts as n/τ_c
independent samples rather than n. The 95 % intervals are ±1.96 σ, marginal (over the others
and the window corrections); they are linearised and say nothing about a model that is wrong.

**Identifiability** is checked before fitting, at the starting values: the same covariance
with the noise model's variances (s_c = 1, τ_c = 1) is the Cramér–Rao bound of the bag. A
parameter whose bound leaves its 95 % interval wider than ``max_uncertainty`` of its value
is not identifiable from the bag: the fit is refused, naming it and what the bag lacks.

**Validation** uses the held-out windows: with the fitted parameters fixed, each window's
four corrections are fitted on its first :data:`VALIDATION_INIT` samples only, and the NRMSE
is computed on the rest of it (data never used for anything).

NRMSE of a channel: RMS(re-simulated − measured) / (max − min of the measured) over the rows
compared.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from barrel_ros.core.config import spec
from barrel_ros.core.errors import IdentificationError
from barrel_ros.core.identify.data import (
    Excitation,
    IdentificationData,
    excitation,
    smoothed,
)
from barrel_ros.core.identify.parameters import (
    DEFAULT_KEYS,
    FitParameter,
    fit_parameters,
    with_values,
)
from barrel_ros.core.identify.resimulate import (
    CHANNELS,
    CORRECTION_SCALES,
    CORRECTIONS,
    Measured,
    Resimulator,
    Windows,
    make_windows,
)
from barrel_ros.core.rig.params import RigParameters

FloatArray = npt.NDArray[np.float64]

#: z value of a two-sided 95 % interval.
Z95 = 1.959963984540054
#: Samples at the start of a held-out window used to estimate its initial state.
VALIDATION_INIT = 50
#: Bound of a window correction, in units of its scale (see resimulate.CORRECTION_SCALES).
CORRECTION_BOUND = 20.0
#: Residual of a diverged re-simulation [noise standard deviations].
DIVERGED = 1e3
#: Relative forward-difference step of the Jacobian (unknowns of order 1).
DIFF_STEP = 1e-5
#: Longest lag scanned for the residuals' autocorrelation [samples].
MAX_LAG = 400


@dataclasses.dataclass(frozen=True)
class FitSettings:
    """How a fit is set up.

    Attributes:
        keys: Rig parameters to fit (dotted keys).
        window: Window length [s].
        validation_share: Share of the windows held out for validation.
        max_uncertainty: Largest relative half-width of a parameter's 95 % interval that the
            bag's Cramér–Rao bound may leave for it to count as identifiable.
        max_evaluations: Most residual evaluations of the optimiser.
        fit_offsets: Fit the pressure sensor offsets too.
        workers: Threads re-simulating the Jacobian's columns (the compiled re-simulation
            releases the GIL).
    """

    keys: tuple[str, ...] = DEFAULT_KEYS
    window: float = spec(1.0, 's', (0.2, 10.0), 'designed',
                         'Window length of the multiple shooting')
    validation_share: float = spec(0.3, '1', (0.0, 0.8), 'designed',
                                   'Share of the windows held out for validation (the last)')
    max_uncertainty: float = spec(0.25, '1', (1e-4, 10.0), 'designed',
                                  "Largest 95 % half-width (relative) the bag's Cramér–Rao "
                                  'bound may leave a parameter')
    max_evaluations: int = spec(60, '1', (1, 10000), 'designed',
                                'Most residual evaluations of the optimiser', integer=True)
    fit_offsets: bool = True
    workers: int = spec(2, '1', (1, 64), 'designed',
                        'Threads re-simulating the Jacobian columns', integer=True)


@dataclasses.dataclass(frozen=True)
class Estimate:
    """One fitted unknown.

    Attributes:
        parameter: What was fitted (unit, bounds, start).
        value: Fitted value [unit].
        low: Lower end of the 95 % interval [unit].
        high: Upper end of the 95 % interval [unit].
        crb_half_width: The bag's Cramér–Rao 95 % half-width at the start, relative.
        at_bound: Whether the estimate sits on a bound of the fit.
    """

    parameter: FitParameter
    value: float
    low: float
    high: float
    crb_half_width: float
    at_bound: bool

    @property
    def half_width(self) -> float:
        """Relative half-width of the 95 % interval (absolute for a zero estimate)."""
        hw = 0.5 * (self.high - self.low)
        return hw / abs(self.value) if self.value else hw

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        p = self.parameter
        return {'key': p.key, 'unit': p.unit, 'start': p.start, 'value': self.value,
                'ci95': [self.low, self.high], 'ci95_relative_half_width': self.half_width,
                'crb_relative_half_width': self.crb_half_width, 'at_bound': self.at_bound,
                'in_rig_file': p.in_rig_file, 'bounds': [p.low, p.high]}


@dataclasses.dataclass(frozen=True)
class Signals:
    """Measured and re-simulated signals of one part of the bag (rows × channels).

    Attributes:
        time: Time of each row [s].
        measured: Angle [rad], pressure A, B [Pa] (NaN where not compared).
        simulated: The same, re-simulated.
        window_starts: Time of each window's start [s].
    """

    time: FloatArray
    measured: FloatArray
    simulated: FloatArray
    window_starts: FloatArray


@dataclasses.dataclass(frozen=True)
class IdentificationResult:
    """Everything a fit found.

    Attributes:
        source: The bag.
        params: The rig parameters with the fitted values.
        estimates: One per unknown (rig parameters, then offsets).
        nrmse_fit: NRMSE per channel on the fitted windows.
        nrmse_validation: NRMSE per channel on the held-out windows (empty without).
        nrmse_start: NRMSE per channel on the fitted windows with the starting values.
        correlation: Correlation matrix of the estimates.
        autocorrelation: τ_c per channel [samples].
        excitation: What the bag exercises.
        settings: The fit's settings.
        evaluations: Residual evaluations.
        seconds: Wall time of the fit [s].
        optimizer_status: scipy's message.
        fit_signals: Measured vs re-simulated, fitted windows.
        validation_signals: The same, held-out windows (``None`` without).
        notes: What was filled in, left out or is worth knowing.
    """

    source: str
    params: RigParameters
    estimates: tuple[Estimate, ...]
    nrmse_fit: dict[str, float]
    nrmse_validation: dict[str, float]
    nrmse_start: dict[str, float]
    correlation: FloatArray
    autocorrelation: dict[str, float]
    excitation: Excitation
    settings: FitSettings
    evaluations: int
    seconds: float
    optimizer_status: str
    fit_signals: Signals
    validation_signals: Signals | None
    notes: tuple[str, ...]

    def estimate(self, key: str) -> Estimate:
        """The estimate of ``key``."""
        for e in self.estimates:
            if e.parameter.key == key:
                return e
        raise KeyError(key)


def noise_levels(params: RigParameters) -> FloatArray:
    """Measurement noise standard deviation of each channel: angle [rad], pressures [Pa]."""
    quantum = 2.0 * math.pi / (1 << params.sensors.encoder_bits)
    sd_p = max(params.sensors.pressure_noise * params.sensors.pressure_range,
               params.sensors.pressure_range / (1 << params.sensors.pressure_adc_bits)
               / math.sqrt(12.0))
    return np.array([quantum / math.sqrt(12.0), sd_p, sd_p])


#: Lowest port pressure at which a window may start [Pa] (clear of cavitation and the
#: sensors' zero clip).
START_PRESSURE = 0.3e6


def startable(data: IdentificationData, params: RigParameters) -> npt.NDArray[np.bool_]:
    """Rows a window may start at: encoder read, both pressures read and clear of their limits."""
    high = 0.98 * params.sensors.pressure_range
    ok: npt.NDArray[np.bool_] = np.isfinite(data.angle)
    for p in (data.pressure_a, data.pressure_b):
        with np.errstate(invalid='ignore'):
            ok &= np.isfinite(p) & (p > START_PRESSURE) & (p < high)
    return ok


def nrmse(measured: FloatArray, simulated: FloatArray) -> dict[str, float]:
    """NRMSE [1] per channel: RMS of the difference over the range of the measured."""
    out = {}
    for i, name in enumerate(CHANNELS):
        ok = np.isfinite(measured[:, i]) & np.isfinite(simulated[:, i])
        if ok.sum() < 2:
            out[name] = math.nan
            continue
        m = measured[ok, i]
        span = float(m.max() - m.min())
        rms = float(np.sqrt(np.mean((simulated[ok, i] - m) ** 2)))
        out[name] = rms / span if span > 0 else math.inf
    return out


def integrated_autocorrelation(r: FloatArray,
                               rows: Sequence[npt.NDArray[np.int64]]) -> float:
    """τ = 1 + 2 Σ ρ_k of residual ``r`` over contiguous pieces ``rows`` (indices into r)."""
    pieces = [r[idx] for idx in rows]
    pieces = [p[np.isfinite(p)] - 0.0 for p in pieces]
    var = float(np.mean(np.concatenate(pieces) ** 2)) if pieces else 0.0
    if var <= 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, MAX_LAG):
        num = 0.0
        count = 0
        for p in pieces:
            if p.shape[0] > k:
                num += float(np.dot(p[:-k], p[k:]))
                count += p.shape[0] - k
        if not count:
            break
        rho = num / count / var
        if rho < 0.05:
            break
        tau += 2.0 * rho
    return tau


class Problem:
    """The least-squares problem of one bag (see the module docstring).

    Args:
        params: Starting rig parameters.
        data: The bag's data.
        settings: What to fit and how.
        measured: Its smoothed signals.
        windows: Fitted windows.
    """

    def __init__(self, params: RigParameters, data: IdentificationData,
                 unknowns: tuple[FitParameter, ...], measured: Measured, windows: Windows, *,
                 offsets: tuple[float, float] = (0.0, 0.0), compare: int | None = None,
                 workers: int = 1) -> None:
        self.base = params
        self.unknowns = unknowns
        self.rig_unknowns = [u for u in self.unknowns if u.in_rig_file]
        self.windows = windows
        self.fixed_offsets = offsets
        self.sim = Resimulator(params, measured, windows)
        self.sigma = noise_levels(params)
        meas = data.measurements()
        per_window = [windows.rows(w)[:compare] for w in range(len(windows))]
        self.rows = np.concatenate(per_window)
        self.window_of = np.concatenate([np.full(r.shape[0], w)
                                         for w, r in enumerate(per_window)])
        self.measured = meas[self.rows]
        self.valid = np.isfinite(self.measured)
        self.n_global = len(self.unknowns)
        self.n_windows = len(windows)
        self.evaluations = 0
        self.workers = workers
        self._cache: tuple[FloatArray, FloatArray] | None = None

    @property
    def size(self) -> int:
        """Number of unknowns."""
        return self.n_global + 4 * self.n_windows

    def start(self) -> FloatArray:
        """Scaled starting point: every parameter at its start, corrections zero."""
        z = np.zeros(self.size)
        z[:self.n_global] = [u.start / u.scale for u in self.unknowns]
        return z

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Scaled bounds."""
        lo = np.full(self.size, -CORRECTION_BOUND)
        hi = np.full(self.size, CORRECTION_BOUND)
        lo[:self.n_global] = [u.low / u.scale for u in self.unknowns]
        hi[:self.n_global] = [u.high / u.scale for u in self.unknowns]
        return lo, hi

    def decode(self, z: FloatArray) -> tuple[RigParameters, tuple[float, float], FloatArray]:
        """Rig parameters, offsets and corrections of scaled point ``z``."""
        values = {u.key: float(z[i]) * u.scale for i, u in enumerate(self.unknowns)}
        params = with_values(self.base, {k: v for k, v in values.items() if '.' in k})
        offsets = (values.get('pressure_offset_a', self.fixed_offsets[0]),
                   values.get('pressure_offset_b', self.fixed_offsets[1]))
        corr = z[self.n_global:].reshape(self.n_windows, 4) * CORRECTION_SCALES
        return params, offsets, corr

    def simulate(self, z: FloatArray) -> FloatArray:
        """Re-simulated channels on the compared rows."""
        params, offsets, corr = self.decode(z)
        self.evaluations += 1
        return self.sim.run(params, offsets, corr)[self.rows]

    def residuals(self, z: FloatArray) -> FloatArray:
        """Weighted residuals (rows × channels, flattened)."""
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[1]
        r = (self.simulate(z) - self.measured) / self.sigma
        r = np.where(self.valid, r, 0.0)
        r = np.where(np.isfinite(r), r, DIVERGED)
        flat: FloatArray = r.ravel()
        self._cache = (z.copy(), flat)
        return flat

    def jacobian(self, z: FloatArray) -> FloatArray:
        """Forward-difference Jacobian (see the module docstring)."""
        f0 = self.residuals(z)
        jac = np.zeros((f0.shape[0], self.size))
        points = []
        steps = []
        for j in range(self.n_global):
            step = DIFF_STEP * max(1.0, abs(float(z[j])))
            zj = z.copy()
            zj[j] += step
            points.append(zj)
            steps.append(step)
        for k in range(4):
            zk = z.copy()
            zk[self.n_global + 4 * np.arange(self.n_windows) + k] += DIFF_STEP
            points.append(zk)
            steps.append(DIFF_STEP)
        if self.workers > 1:
            with ThreadPoolExecutor(self.workers) as pool:
                values = list(pool.map(self._raw, points))
        else:
            values = [self._raw(p) for p in points]
        for j in range(self.n_global):
            jac[:, j] = (values[j] - f0) / steps[j]
        rows3 = np.repeat(self.window_of, 3)
        every = np.arange(f0.shape[0])
        for k in range(4):
            jac[every, self.n_global + 4 * rows3 + k] = (values[self.n_global + k] - f0) / (
                DIFF_STEP)
        return jac

    def _raw(self, z: FloatArray) -> FloatArray:
        r = (self.simulate(z) - self.measured) / self.sigma
        r = np.where(self.valid, r, 0.0)
        out: FloatArray = np.where(np.isfinite(r), r, DIVERGED).ravel()
        return out

    def covariance(self, jac: FloatArray, scale: FloatArray, tau: FloatArray) -> FloatArray:
        """Sandwich covariance of the scaled unknowns (see the module docstring).

        Args:
            jac: Weighted Jacobian.
            scale: s_c² per channel.
            tau: τ_c per channel.
        """
        a = jac.T @ jac
        b = np.zeros_like(a)
        for c in range(3):
            jc = jac[c::3]
            b += tau[c] * scale[c] * (jc.T @ jc)
        inv = np.linalg.pinv(a)
        cov: FloatArray = inv @ b @ inv
        return cov

    def cluster_covariance(self, jac: FloatArray, residuals: FloatArray) -> FloatArray:
        """Window-clustered sandwich covariance: (JᵀJ)⁻¹·Σ_w g_w g_wᵀ·(JᵀJ)⁻¹, g_w = J_wᵀ r_w.

        Robust to residuals correlated within a window and to model errors that differ
        between windows; scaled by G/(G − 1) for G windows.
        """
        a = jac.T @ jac
        inv = np.linalg.pinv(a)
        rows3 = np.repeat(self.window_of, 3)
        b = np.zeros_like(a)
        for w in range(self.n_windows):
            sel = rows3 == w
            g = jac[sel].T @ residuals[sel]
            b += np.outer(g, g)
        g_count = max(self.n_windows, 2)
        cov: FloatArray = inv @ b @ inv * (g_count / (g_count - 1))
        return cov


def _refuse(problem: Problem, crb: FloatArray, ex: Excitation, settings: FitSettings,
            source: str) -> None:
    """Refuse a fit whose bag cannot determine some parameters (see the module docstring)."""
    bad = [(u.key, float(crb[i])) for i, u in enumerate(problem.rig_unknowns)
           if not crb[i] <= settings.max_uncertainty]
    if not bad:
        return
    lacking = ex.lacking()
    why = ('the bag ' + ', '.join(lacking)) if lacking else (
        'the bag does not exercise them enough')
    names = ', '.join(f'{k} (±{100 * w:.0f} % at best)' if math.isfinite(w) else
                      f'{k} (no effect at all)' for k, w in bad)
    msg = (f'{source}: too little excitation: {why}; cannot identify {names} (the 95 % '
           f'interval this bag allows exceeds ±{100 * settings.max_uncertainty:.0f} %). Record '
           'an excitation run (simulate --trajectory excitation, or the trajectory node with '
           'trajectory:=excitation), or fit fewer parameters (--params)')
    raise IdentificationError(msg)


def _signals(data: IdentificationData, sim: FloatArray, windows: Windows) -> Signals:
    rows = np.concatenate([windows.rows(w) for w in range(len(windows))])
    meas = np.full((len(data), 3), np.nan)
    meas[rows] = data.measurements()[rows]
    out = np.full((len(data), 3), np.nan)
    out[rows] = sim[rows]
    return Signals(data.time, meas, out, data.time[windows.starts])


def _split(windows: Windows) -> tuple[Windows, Windows | None]:
    fit = ~windows.validation
    held = windows.validation

    def part(mask: npt.NDArray[np.bool_]) -> Windows:
        carry = windows.carry[mask].copy()
        carry[0] = False
        return Windows(windows.starts[mask], windows.lengths[mask], carry,
                       windows.validation[mask])

    return part(fit), (part(held) if held.any() else None)


def _validate(params: RigParameters, offsets: tuple[float, float], data: IdentificationData,
              measured: Measured, windows: Windows, workers: int
              ) -> tuple[dict[str, float], Signals]:
    """Held-out NRMSE: corrections fitted on each window's first samples only."""
    init = Problem(params, data, (), measured, windows, offsets=offsets,
                   compare=VALIDATION_INIT, workers=workers)
    lo, hi = init.bounds()
    sol = least_squares(init.residuals, init.start(), jac=init.jacobian, bounds=(lo, hi),
                        method='trf', x_scale=1.0, max_nfev=30)
    full = init.sim.run(*init.decode(sol.x))
    scored = np.concatenate([windows.rows(w)[VALIDATION_INIT:] for w in range(len(windows))])
    return nrmse(data.measurements()[scored], full[scored]), _signals(data, full, windows)


def identify(data: IdentificationData, params: RigParameters,
             settings: FitSettings | None = None,
             progress: Callable[[str], None] | None = None) -> IdentificationResult:
    """Fit ``settings.keys`` of ``params`` to the bag ``data`` (see the module docstring).

    Args:
        data: The bag's commands and measurements.
        params: Starting rig parameters (also what is not fitted: geometry, balancing, …).
        settings: What to fit and how (default: :class:`FitSettings`).
        progress: Called with a line of text at each stage.

    Returns:
        The estimates, intervals, NRMSE and signals.

    Raises:
        IdentificationError: If the bag is too short for one fitted window, or cannot
            determine a chosen parameter (too little excitation; names the parameters).
        ParameterError: On a key that cannot be fitted.
    """
    settings = settings or FitSettings()
    say = progress or (lambda _: None)
    t0 = time.perf_counter()
    ts = data.sample_period
    delay = params.sensors.command_delay
    measured = smoothed(data, delay)
    ex = excitation(data, measured, params.valve.input_limit)
    window = max(VALIDATION_INIT * 2, round(settings.window / ts))
    first = max(delay + 1, 11)
    try:
        all_windows = make_windows(len(data), first, window, settings.validation_share,
                                   startable(data, params))
    except ValueError as err:
        msg = (f'{data.source}: {len(data)} samples ({len(data) * ts:.2f} s) are too short: '
               f'{err}; identification needs at least two windows of {settings.window:g} s')
        raise IdentificationError(msg) from err
    fit_windows, held_windows = _split(all_windows)
    unknowns = fit_parameters(params, settings.keys, offsets=settings.fit_offsets)
    problem = Problem(params, data, unknowns, measured, fit_windows, workers=settings.workers)
    names = [u.key for u in problem.unknowns]
    say(f'{len(data)} samples, {len(fit_windows)} fitted windows of {window * ts:g} s, '
        f'{0 if held_windows is None else len(held_windows)} held out; unknowns: '
        f'{", ".join(names)} and {4 * len(fit_windows)} window corrections')

    # corrections first, at the starting parameters (so the CRB sees settled windows)
    z = problem.start()
    lo, hi = problem.bounds()
    ng = problem.n_global
    start_sim = problem.sim.run(*problem.decode(z))
    nrmse_start = nrmse(problem.measured, start_sim[problem.rows])

    jac0 = problem.jacobian(z)
    cov0 = problem.covariance(jac0, np.ones(3), np.ones(3))
    crb = np.array([Z95 * math.sqrt(max(cov0[i, i], 0.0)) * u.scale / abs(u.start)
                    if u.start else math.inf for i, u in enumerate(problem.unknowns)])
    say('Cramér–Rao 95 % half-widths at the start: ' + ', '.join(
        f'{u.key} ±{100 * crb[i]:.2g} %' for i, u in enumerate(problem.rig_unknowns)))
    _refuse(problem, crb, ex, settings, data.source)

    sol = least_squares(problem.residuals, z, jac=problem.jacobian, bounds=(lo, hi),
                        method='trf', x_scale=1.0, max_nfev=settings.max_evaluations,
                        ftol=1e-6, xtol=1e-6, gtol=1e-10)
    z = sol.x
    fitted, offsets, _ = problem.decode(z)
    f = problem.residuals(z).reshape(-1, 3)
    jac = problem.jacobian(z)
    pieces = []
    pos = 0
    for w in range(len(fit_windows)):
        n = int(fit_windows.lengths[w])
        pieces.append(np.arange(pos, pos + n, dtype=np.int64))
        pos += n
    s2 = np.array([float(np.mean(f[problem.valid[:, c], c] ** 2)) for c in range(3)])
    tau = np.array([integrated_autocorrelation(np.where(problem.valid[:, c], f[:, c], np.nan),
                                               pieces) for c in range(3)])
    cov = problem.covariance(jac, s2, tau)
    robust = problem.cluster_covariance(jac, f.ravel())
    sd = np.sqrt(np.clip(np.maximum(np.diag(cov), np.diag(robust))[:ng], 0.0, None))
    estimates = []
    for i, u in enumerate(problem.unknowns):
        value = float(z[i]) * u.scale
        half = Z95 * float(sd[i]) * u.scale
        at_bound = bool(z[i] <= lo[i] + 1e-6 or z[i] >= hi[i] - 1e-6)
        estimates.append(Estimate(u, value, value - half, value + half, float(crb[i]),
                                  at_bound))
    dg = np.sqrt(np.clip(np.diag(cov)[:ng], 1e-300, None))
    corr = cov[:ng, :ng] / np.outer(dg, dg)
    full = problem.sim.run(*problem.decode(z))
    fit_signals = _signals(data, full, fit_windows)
    nrmse_fit = nrmse(problem.measured, full[problem.rows])
    say(f'fitted in {sol.nfev} iterations ({problem.evaluations} re-simulations, '
        f'{time.perf_counter() - t0:.1f} s): {sol.message}')
    nrmse_val: dict[str, float] = {}
    val_signals = None
    if held_windows is not None:
        nrmse_val, val_signals = _validate(fitted, offsets, data, measured, held_windows,
                                           settings.workers)
    notes = list(data.notes)
    notes.extend(f'{e.parameter.key} ended on a bound of its valid range ({e.value:g} '
                 f'{e.parameter.unit}): the interval is not meaningful there'
                 for e in estimates if e.at_bound)
    return IdentificationResult(
        source=data.source, params=fitted, estimates=tuple(estimates), nrmse_fit=nrmse_fit,
        nrmse_validation=nrmse_val, nrmse_start=nrmse_start, correlation=corr,
        autocorrelation=dict(zip(CHANNELS, tau.tolist(), strict=True)), excitation=ex,
        settings=settings, evaluations=problem.evaluations,
        seconds=time.perf_counter() - t0, optimizer_status=str(sol.message),
        fit_signals=fit_signals, validation_signals=val_signals, notes=tuple(notes))


__all__ = ['CORRECTIONS', 'Estimate', 'FitSettings', 'IdentificationResult', 'Signals',
           'identify', 'nrmse']
