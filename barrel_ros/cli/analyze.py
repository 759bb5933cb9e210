"""``analyze``: metrics, figures and a report of one recorded run (a contract bag).

Takes a rosbag2 MCAP directory or a bare ``.mcap`` file (from ``simulate``, the ROS suite's
recorder or the real rig through HIL) and writes into ``--out``:

* ``metrics.json``: per phase for PTP (initial hold, ascending, hold, descending, hold) or over
  the whole run after the blend-in for sines: max |e|, RMS, steady-state error, signed range,
  control RMS, saturation time, chattering (TV(u)/s, power above 20 Hz); observer accuracy
  against ground truth where the bag has it; loop timing where the bag has receive times;
* PNG figures in the style of the paper's Figures 5–15 (tracking, error, sliding variable,
  control voltage, port pressures, observer) and the balancing torque curve of the rig;
* ``report.html``: one self-contained file with the tables and the figures.

Live changes of gains and limits during the run (``ros2 param set``, recorded on the tuning
topics) are marked: the text says at which sample and time each applied and what it set, and
``metrics.json`` lists them under ``tuning_changes`` (node, sample, t_s, values); the metrics are
still over the whole phases.

The metrics table is printed too. Degrees, volts and MPa on the human side; e = θ − θd on the
true angle where the bag has ground truth, else on the encoder angle. A partial bag (recorder
killed, file truncated) is analysed up to its last complete chunk, with a warning; a bag that
cannot be analysed gives one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from barrel_ros.cli.arguments import (
    BLEND,
    SETTLE_ARG,
    ArgumentParser,
    fail,
    json_safe,
)
from barrel_ros.core.analysis.observer_accuracy import SETTLE, ObserverAccuracy
from barrel_ros.core.analysis.report import text_table
from barrel_ros.core.analysis.run_analysis import Analysis, analyze_run_data
from barrel_ros.core.analysis.segments import SegmentMetrics
from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS
from barrel_ros.core.errors import BarrelError
from barrel_ros.core.rig.balancing import balance_curve
from barrel_ros.core.rig.params import load_rig_parameters
from barrel_ros.core.units import DEG_PER_RAD

if TYPE_CHECKING:
    from barrel_ros.bag.dataset import RunData


def analysis_dict(a: Analysis[RunData], figures: dict[str, Path] | None = None) -> dict[str, Any]:
    """The JSON document of an analysis (degrees, volts, seconds, milliseconds)."""
    run = a.run
    timing = run.timing
    obs: dict[str, Any] | None = None
    if a.observer is not None:
        obs = {'t_start_s': a.observer.t_start, 'channels': a.observer.to_dict(),
               'ground_truth': run.truth is not None}
    doc: dict[str, Any] = json_safe({  # type: ignore[assignment]
        'bag': str(run.path),
        'config': json.loads(run.config_text) if run.config_text and run.config else None,
        'trajectory': a.trajectory,
        'angle_source': run.angle_source,
        'complete': run.info.complete, 'metadata': run.info.metadata,
        'samples': len(run), 'samples_analysed': a.samples_used,
        'duration_s': float(run.time[-1] - run.time[0]) + run.sample_period,
        'sample_period_s': run.sample_period,
        'command_source': run.command_source,
        'exclude_before_s': a.segments.exclude_before,
        'phases': [p.to_dict() for p in a.segments.phases],
        'whole_run': a.segments.whole.to_dict(),
        'paper': a.paper_figures(),
        'observer': obs,
        'segment': run.segment.to_dict() if run.segment is not None else None,
        'streams': {name: join.to_dict() for name, join in run.streams.items()},
        'stamps_out_of_range': run.stamps_out_of_range,
        'timing': {
            'samples': timing.samples, 'first_index': timing.first_index,
            'last_index': timing.last_index, 'missed_encoder': timing.missed_encoder,
            'missing_command': timing.missing_command, 'missed': timing.missed,
            'period_ms': {'p50': timing.period_p50, 'p99': timing.period_p99,
                          'max': timing.period_max},
            'latency_ms': timing.latency_percentiles() or None,
            'latency_source': timing.latency_source or None, 'note': timing.note or None,
            'unmatched_commands': timing.unmatched_commands,
            'stamps_out_of_range': timing.stamps_out_of_range},
        'tuning_changes': [e.to_dict(_event_time(run, e.change.index)) for e in run.tuning],
        'warnings': [*run.warnings, *a.warnings],
        'figures': {k: str(v) for k, v in (figures or {}).items()},
    })
    return doc


def _event_time(run: RunData, index: int) -> float | None:
    """Time [s] in the run of sample ``index`` (``None`` if the run does not have it)."""
    i = int(np.searchsorted(run.index, index))
    if i < len(run) and int(run.index[i]) == index:
        return float(run.time[i])
    return None


def tuning_lines(run: RunData) -> list[str]:
    """One line per live change: sample, time, node and the values it set."""
    lines = []
    for e in run.tuning:
        t = _event_time(run, e.change.index)
        when = f't = {t:.3f} s' if t is not None else 'outside the analysed samples'
        values = ', '.join(f'{k} = {v:.6g}' for k, v in e.change.values.items())
        lines.append(f'gains changed at sample {e.change.index} ({when}), {e.node}: {values}')
    return lines


def _fmt(x: float, digits: int = 3) -> str:
    return '—' if not math.isfinite(x) else f'{x:.{digits}f}'


_HEADER = ('phase', 't [s]', 'max|e| [°]', 'RMS [°]', 'steady [°]', 'steady max [°]',
           'e range [°]', 'u RMS [V]', 'hold u std [V]', 'hold pB std [MPa]', 'sat [s]',
           'TV(u) [V/s]', 'P>20Hz [%]')


def _row(p: SegmentMetrics) -> list[str]:
    return [p.label, f'{p.t_start:.2f}–{p.t_end:.2f}', _fmt(p.max_abs * DEG_PER_RAD),
            _fmt(p.rms * DEG_PER_RAD), _fmt(p.steady_mean_abs * DEG_PER_RAD),
            _fmt(p.steady_max_abs * DEG_PER_RAD),
            f'{_fmt(p.min * DEG_PER_RAD)} … {_fmt(p.max * DEG_PER_RAD)}', _fmt(p.u_rms, 2),
            _fmt(p.steady_u_std, 3), _fmt(p.steady_pressure_b_std * 1e-6, 3),
            _fmt(p.saturation_time, 3), _fmt(p.tv_rate, 1), _fmt(100.0 * p.hf_fraction, 2)]


def metric_rows(a: Analysis[RunData]) -> list[list[str]]:
    """Rows of the phase table (phases, then the whole window)."""
    return [_row(p) for p in a.segments.phases] + [_row(a.segments.whole)]


def _observer_rows(obs: ObserverAccuracy) -> list[list[str]]:
    scale = {'rad': (DEG_PER_RAD, '°'), 'rad/s': (DEG_PER_RAD, '°/s'),
             'rad/s^2': (DEG_PER_RAD, '°/s²')}
    rows = []
    for c in obs.channels:
        k, unit = scale.get(c.unit, (1.0, c.unit))
        rows.append([c.name, f'{c.rms * k:.4g}', f'{c.max_abs * k:.4g}', f'{c.mean * k:.4g}',
                     unit])
    return rows


def _timing_lines(run: RunData) -> list[str]:
    t = run.timing
    lines = [f'samples {t.samples} (k = {t.first_index} … {t.last_index}), missed {t.missed} '
             f'({t.missed_encoder} encoder gaps, {t.missing_command} without command); '
             f'period p50 {_fmt(t.period_p50)} ms, p99 {_fmt(t.period_p99)} ms, max '
             f'{_fmt(t.period_max)} ms',
             f"the rig's stream lost {t.missed_encoder} of "
             f'{t.last_index - t.first_index + 1} samples (index gaps: frames the rig or the '
             "emulator's late ticks dropped, or lost before the recorder)"
             if t.missed_encoder else "the rig's stream lost no sample (no index gap)"]
    if t.stamps_out_of_range:
        lines.append(f'{t.stamps_out_of_range} encoder stamps out of range (not timed)')
    lat = t.latency_percentiles()
    if lat:
        lines.append(f'latency ({t.latency_source}): p50 {lat["p50"]:.3f} ms, p90 '
                     f'{lat["p90"]:.3f} ms, p99 {lat["p99"]:.3f} ms, max {lat["max"]:.3f} ms')
    elif t.note:
        lines.append(t.note)
    if t.unmatched_commands:
        lines.append(f'{t.unmatched_commands} bare commands paired with no controller state')
    return lines


def _data_lines(run: RunData) -> list[str]:
    """What the analysis left out of the bag: outside the controlled segment, dropped."""
    lines = []
    if run.segment is not None and run.segment.note:
        lines.append(f'controlled segment: {run.segment.note}')
    for join in run.streams.values():
        if join.malformed or join.duplicates:
            lines.append(f'dropped from {join.topic}: {join.malformed} messages with a '
                         f'malformed sample index, {join.duplicates} repeating one')
    return lines


def terminal_report(a: Analysis[RunData]) -> str:
    """The metrics as printed on the terminal."""
    run = a.run
    lines = [run.title(),
             f'{a.trajectory}: {len(run)} samples, '
             f'{run.time[-1] - run.time[0] + run.sample_period:.2f} s; e = θ − θd on the '
             f'{run.angle_source} angle'
             + (f'; after a {a.segments.exclude_before:g} s blend-in'
                if a.segments.exclude_before else ''),
             text_table(_HEADER, metric_rows(a))]
    if a.observer is not None:
        truth = 'vs ground truth' if run.truth is not None else '(no ground truth)'
        lines += [f'observer {truth}, after {a.observer.t_start:.2f} s:',
                  text_table(('channel', 'RMS', 'max|err|', 'bias', 'unit'),
                             _observer_rows(a.observer))]
    lines += ['loop timing: ' + '; '.join(_timing_lines(run))]
    lines += tuning_lines(run)
    lines += _data_lines(run)
    return '\n'.join(lines)


def balance_figure(run: RunData | None, rig_params: Path | None, out: Path,
                   notes: list[str]) -> Path:
    """The balancing torque curve of the run's rig (or ``rig_params``) as ``balance.png``.

    Raises:
        BarrelError: If an explicitly given rig parameter file is invalid.
    """
    path: str | None = str(rig_params) if rig_params else None
    if path is None and run is not None and run.config is not None and run.config.rig_params:
        if Path(run.config.rig_params).is_file():
            path = run.config.rig_params
        else:
            notes.append(f'the recorded rig parameter file {run.config.rig_params} is not here: '
                         'balancing curve of the built-in defaults')
    from barrel_ros.viz.rig import plot_balance_curve  # noqa: PLC0415 (matplotlib: figures only)

    params = load_rig_parameters(path)
    curve = balance_curve(params)
    title = (f'Balancing torque ({path or "default rig parameters"}): max |residual| '
             f'{curve.max_abs_residual:.0f} N·m')
    return plot_balance_curve(curve, out / 'balance.png', title=title)


def html_sections(a: Analysis[RunData]) -> list[tuple[str, str]]:
    """The report's tables as HTML sections."""
    from barrel_ros.viz import run as viz  # noqa: PLC0415 (matplotlib: figures only)

    run = a.run
    sections = [('Metrics', viz.html_table(_HEADER, metric_rows(a)))]
    if a.observer is not None:
        sections.append(('Observer accuracy' + (' vs ground truth' if run.truth else ''),
                         viz.html_table(('channel', 'RMS', 'max|err|', 'bias', 'unit'),
                                        _observer_rows(a.observer))))
    sections.append(('Loop timing', '<p>' + '<br>'.join(_timing_lines(run)) + '</p>'))
    if run.tuning:
        sections.append(('Live changes', '<p>' + '<br>'.join(tuning_lines(run)) + '</p>'))
    if _data_lines(run):
        sections.append(('Left out', '<p>' + '<br>'.join(_data_lines(run)) + '</p>'))
    if run.config_text:
        sections.append(('Run configuration', f'<pre>{run.config_text}</pre>'))
    return sections


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments (an error: one line naming the option, exit status 2)."""
    parser = ArgumentParser(prog='analyze', description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', type=Path, help='rosbag2 MCAP directory or .mcap file')
    parser.add_argument('--out', type=Path,
                        help='output directory (default: out/analysis/<bag name>)')
    parser.add_argument('--json', type=Path, help='metrics JSON file (default: OUT/metrics.json)')
    parser.add_argument('--no-figures', action='store_true',
                        help='metrics only: no PNG figures, no HTML report')
    parser.add_argument('--rig-params', type=Path,
                        help='rig parameter YAML for the balancing curve (default: the run\'s)')
    parser.add_argument('--trajectory', choices=tuple(TRAJECTORY_KINDS),
                        help='trajectory kind if the bag has no run configuration')
    parser.add_argument('--blend', type=BLEND,
                        help='blend-in [s], 0 … 600: excluded from sines, labelled blend_in for '
                        'PTP (default: recorded, else 4 s sines / 1.5 s PTP)')
    parser.add_argument('--settle', type=SETTLE_ARG, default=SETTLE,
                        help=f'start-up excluded from observer accuracy [s], 0 … 86400 '
                        f'(default {SETTLE})')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    # the bag reader (rosbags' type stores, about half a second) only once the arguments
    # are good, so that --help and a refused option answer at once
    from barrel_ros.bag.dataset import load_run  # noqa: PLC0415

    try:
        run = load_run(args.bag)
        a = analyze_run_data(run, trajectory=args.trajectory, blend=args.blend,
                             settle=args.settle)
        out = args.out or Path('out') / 'analysis' / run.name
        notes = [*run.warnings, *a.warnings]
        figures: dict[str, Path] = {}
        if not args.no_figures:
            from barrel_ros.viz import run as viz  # noqa: PLC0415 (matplotlib: figures only)

            figures = viz.run_figures(run, out)
            figures['balance'] = balance_figure(run, args.rig_params, out, notes)
        doc = analysis_dict(a, figures)
        json_path = args.json or out / 'metrics.json'
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(doc, indent=2, allow_nan=False) + '\n')
        report = None
        if not args.no_figures:
            report = viz.html_report(out / 'report.html', title=run.title(),
                                     sections=html_sections(a), figures=figures, notes=notes)
    except (BarrelError, OSError) as err:
        return fail('analyze', str(err))
    except KeyboardInterrupt:
        fail('analyze', 'interrupted')
        return 130
    for note in notes:
        print(f'analyze: warning: {note}', file=sys.stderr)
    print(terminal_report(a))
    print(f'metrics: {json_path}')
    if report is not None:
        print(f'report: {report} ({len(figures)} figures in {out})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
