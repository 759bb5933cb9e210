"""Run summaries in the paper's terms, built on :mod:`barrel_ros.core.analysis.metrics`.

The paper (Zou 2020, section IV) compares controllers by: PTP ascending max |e|, steady error
after the ascent, descending max |e|, steady error after the descent, and the signed error
range on the sine. :func:`summarize_run` computes those (plus RMS and chattering) from a run's
arrays; sines are analysed after their blend-in.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from barrel_ros.core.analysis.metrics import (
    ASCENDING,
    DESCENDING,
    HOLD_AFTER_ASCENT,
    HOLD_AFTER_DESCENT,
    TrackingReport,
    analyze_run,
)

FloatArray = npt.NDArray[np.float64]
_DEG = 180.0 / math.pi

#: Default blend-in excluded from sine analyses [s] (the trajectories' default blend time).
SINE_BLEND = 4.0


@dataclasses.dataclass(frozen=True)
class RunSummary:
    """The paper's comparison figures of one run, in degrees (NaN where not applicable).

    Attributes:
        trajectory: Trajectory kind.
        ascending_max: PTP max |e| while ascending [deg].
        steady_after_ascent: PTP mean |e| over the last half of the hold after ascent [deg].
        descending_max: PTP max |e| while descending [deg].
        steady_after_descent: PTP mean |e| over the last half of the final hold [deg].
        error_min: Most negative e over the analysed window [deg].
        error_max: Most positive e over the analysed window [deg].
        rms: RMS e over the analysed window [deg].
        overall_max_abs: max |e| over the analysed window [deg].
        u_rms: RMS command [V].
        saturated_fraction: Fraction of samples at the valve limit.
        tv_rate: Total variation of u per second [V/s].
        hf_fraction: Fraction of u's power above 20 Hz.
        report: The full metrics.
    """

    trajectory: str
    ascending_max: float
    steady_after_ascent: float
    descending_max: float
    steady_after_descent: float
    error_min: float
    error_max: float
    rms: float
    overall_max_abs: float
    u_rms: float
    saturated_fraction: float
    tv_rate: float
    hf_fraction: float
    report: TrackingReport


def _first(report: TrackingReport, label: str) -> tuple[float, float]:
    phases = report.phase(label)
    if not phases:
        return math.nan, math.nan
    p = phases[0]
    steady = p.steady.mean_abs * _DEG if p.steady is not None else math.nan
    return p.error.max_abs * _DEG, steady


def summarize_run(time: npt.ArrayLike, true_angle: npt.ArrayLike, reference: npt.ArrayLike,
                  command: npt.ArrayLike, *, trajectory: str,
                  blend_time: float = SINE_BLEND) -> RunSummary:
    """Summarise a run.

    Args:
        time: Sample times [s].
        true_angle: Barrel angle [rad] (true angle offline; the encoder angle for rig bags).
        reference: N×4 array of xd, ẋd, ẍd, x‴d (at least the first two columns) [rad, rad/s].
        command: Valve command [V].
        trajectory: ``ptp`` (segmented into phases) or a sine kind (analysed after blend-in).
        blend_time: Start-up excluded from sine analyses [s].

    Returns:
        The summary.
    """
    ref = np.asarray(reference, dtype=np.float64)
    if trajectory == 'ptp':
        report = analyze_run(time, true_angle, ref[:, 0], command, velocity_ref=ref[:, 1])
    else:
        report = analyze_run(time, true_angle, ref[:, 0], command, exclude_before=blend_time)
    asc_max, _ = _first(report, ASCENDING)
    _, asc_steady = _first(report, HOLD_AFTER_ASCENT)
    desc_max, _ = _first(report, DESCENDING)
    _, desc_steady = _first(report, HOLD_AFTER_DESCENT)
    e = report.error
    return RunSummary(
        trajectory=trajectory, ascending_max=asc_max, steady_after_ascent=asc_steady,
        descending_max=desc_max, steady_after_descent=desc_steady,
        error_min=e.min * _DEG, error_max=e.max * _DEG, rms=e.rms * _DEG,
        overall_max_abs=e.max_abs * _DEG, u_rms=report.effort.rms,
        saturated_fraction=report.effort.saturated_fraction,
        tv_rate=report.chatter.total_variation_rate,
        hf_fraction=report.chatter.hf_power_fraction, report=report)


def summary_table(summary: RunSummary) -> str:
    """A plain-text table of a summary (degrees, volts)."""
    rows = []
    if summary.trajectory == 'ptp':
        rows += [
            ('ascending max |e|', f'{summary.ascending_max:.3f}°'),
            ('steady |e| after ascent', f'{summary.steady_after_ascent:.3f}°'),
            ('descending max |e|', f'{summary.descending_max:.3f}°'),
            ('steady |e| after descent', f'{summary.steady_after_descent:.3f}°'),
        ]
    rows += [
        ('error range (e = θ − θd)', f'{summary.error_min:+.3f}° … {summary.error_max:+.3f}°'),
        ('RMS error', f'{summary.rms:.3f}°'),
        ('RMS command', f'{summary.u_rms:.2f} V'),
        ('saturated', f'{100 * summary.saturated_fraction:.1f} %'),
        ('chattering: TV(u)/s, power > 20 Hz', f'{summary.tv_rate:.1f} V/s, '
                                                f'{100 * summary.hf_fraction:.2f} %'),
    ]
    width = max(len(k) for k, _ in rows)
    return '\n'.join(f'  {k:<{width}}  {v}' for k, v in rows)
