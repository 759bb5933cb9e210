"""What ``identify`` writes: the fitted rig file, a JSON report and a Markdown summary.

The rig file is complete (every parameter, as ``config/rig.yaml``): the fitted ones carry
``source: "identified from <bag>"`` and a comment with their 95 % interval; the rest keep the
starting file's values and sources. Degrees, MPa and percent on the human side of the
Markdown; SI in the JSON.
"""

from __future__ import annotations

import math
from typing import Any

from barrel_ros.core.identify.fit import Estimate, IdentificationResult
from barrel_ros.core.identify.resimulate import CHANNELS
from barrel_ros.core.rig.__main__ import rig_yaml_text

HEADER = """\
# Rig parameters identified from a bag by `identify` (barrel_ros).
#
# Each entry: {{value, unit, source}}. The fitted ones say `source: "identified from <bag>"`
# with their 95 % confidence interval in the comment above them; the others are those of the
# starting rig file. Load with --rig-params (simulate) or rig_params (the node suite).
# Bag: {bag}
# Fit NRMSE: {fit}; held-out validation NRMSE: {val}
"""


def _percent(values: dict[str, float]) -> str:
    if not values:
        return 'none (no held-out part)'
    return ', '.join(f'{k} {100 * v:.2f} %' for k, v in values.items())


def source_text(bag: str) -> str:
    """The ``source`` recorded for a parameter identified from ``bag``."""
    return f'identified from {bag}'


def interval_note(e: Estimate) -> str:
    """Comment line of a fitted entry: its interval and the starting value."""
    p = e.parameter
    return (f'identified: 95 % CI [{e.low:.6g}, {e.high:.6g}] {p.unit} '
            f'(±{100 * e.half_width:.2g} %), started from {p.start:.6g}')


def rig_file_text(result: IdentificationResult) -> str:
    """The fitted rig file (complete; loads with :func:`load_rig_parameters`)."""
    fitted = [e for e in result.estimates if e.parameter.in_rig_file]
    sources = {e.parameter.key: source_text(result.source) for e in fitted}
    notes = {e.parameter.key: interval_note(e) for e in fitted}
    header = HEADER.format(bag=result.source, fit=_percent(result.nrmse_fit),
                           val=_percent(result.nrmse_validation))
    return rig_yaml_text(result.params, sources=sources, notes=notes, header=header)


def report_dict(result: IdentificationResult) -> dict[str, Any]:
    """The JSON report (SI units)."""
    keys = [e.parameter.key for e in result.estimates]
    s = result.settings
    return {
        'bag': result.source,
        'estimates': [e.to_dict() for e in result.estimates],
        'nrmse': {'start': result.nrmse_start, 'fit': result.nrmse_fit,
                  'validation': result.nrmse_validation},
        'correlation': {'keys': keys, 'matrix': result.correlation.tolist()},
        'residual_autocorrelation_samples': result.autocorrelation,
        'excitation': result.excitation.to_dict(),
        'settings': {'keys': list(s.keys), 'window_s': s.window,
                     'validation_share': s.validation_share,
                     'max_uncertainty': s.max_uncertainty,
                     'max_evaluations': s.max_evaluations, 'fit_offsets': s.fit_offsets},
        'evaluations': result.evaluations,
        'seconds': result.seconds,
        'optimizer': result.optimizer_status,
        'notes': list(result.notes),
    }


def _strongest_correlations(result: IdentificationResult, count: int = 3) -> list[str]:
    keys = [e.parameter.key for e in result.estimates]
    pairs = []
    for i in range(len(keys)):
        for j in range(i + 1, len(keys)):
            pairs.append((abs(float(result.correlation[i, j])), keys[i], keys[j],
                          float(result.correlation[i, j])))
    pairs.sort(reverse=True)
    return [f'{a} / {b}: {r:+.2f}' for _, a, b, r in pairs[:count]]


def markdown(result: IdentificationResult) -> str:
    """A Markdown summary: estimates with intervals, NRMSE per channel, what the bag holds."""
    lines = [f'# Identification of {result.source}', '',
             '| parameter | start | fitted | 95 % interval | ± | unit |',
             '|---|---|---|---|---|---|']
    for e in result.estimates:
        p = e.parameter
        flag = ' (on a bound)' if e.at_bound else ''
        lines.append(f'| `{p.key}` | {p.start:.5g} | {e.value:.5g}{flag} | '
                     f'{e.low:.5g} … {e.high:.5g} | {100 * e.half_width:.2g} % | {p.unit} |')
    lines += ['', '| channel | NRMSE start | NRMSE fit | NRMSE held out |', '|---|---|---|---|']
    for c in CHANNELS:
        val = result.nrmse_validation.get(c, math.nan)
        lines.append(f'| {c} | {100 * result.nrmse_start[c]:.2f} % | '
                     f'{100 * result.nrmse_fit[c]:.2f} % | {100 * val:.2f} % |')
    ex = result.excitation.to_dict()
    lines += ['', f'Bag: {ex["duration_s"]:.1f} s, angle {ex["angle_low_deg"]:.1f}° … '
              f'{ex["angle_high_deg"]:.1f}°, peak speed up {ex["speed_up_deg_s"]:.1f}°/s and '
              f'down {ex["speed_down_deg_s"]:.1f}°/s, command saturated '
              f'{ex["saturated_pct"]:.1f} % of the time.',
              f'Fit: {result.evaluations} re-simulations in {result.seconds:.1f} s '
              f'({result.optimizer_status}). Strongest correlations: '
              + '; '.join(_strongest_correlations(result)) + '.',
              '', 'The intervals are linearised (Jacobian at the solution), each channel\'s '
              'residuals counted as n/τ independent samples (τ: '
              + ', '.join(f'{k} {v:.1f}' for k, v in result.autocorrelation.items())
              + ' samples), or wider where the residuals vary more between windows than '
              'that allows (window-clustered sandwich). They cover the noise, not a wrong '
              'model.']
    if result.notes:
        lines += ['', 'Notes:', *[f'- {n}' for n in result.notes]]
    return '\n'.join(lines) + '\n'
