"""``replay_offline``: re-run the core observer on a bag's encoder and pressure streams.

Tunes ω0 and L on recorded data without the rig: the bag's encoder angle and port pressures
(gauge = absolute − 101325 Pa) go sample by sample through
:class:`~barrel_ros.core.control.observer.ExtendedStateObserver`, configured by a preset (the
run's, else ``tuned``) with optional overrides. Each of ``--omega0``, ``--levant-gain`` and
``--pressure-cutoff`` takes one value or a comma-separated list; every combination is run.

Reported per combination after ``--settle`` seconds: the errors of ξ̂1, ξ̂2, ξ̂3 and d̂ against
ground truth (emulator bags), and always the innovation y − ξ̂1 and the roughness of ξ̂3
(sample-to-sample change), which is what rig data can still tell. Where the bag holds a recorded
estimate, the largest difference to it is reported too (0 when the configuration is the run's).
Units: ω0 and the pressure cutoff in rad/s, L in rad/s³; degrees in the table.

**Live changes.** The observer changes the run made with ``ros2 param set`` (recorded on
``/barrel/observer/tuning``) are applied at the samples the observer applied them, as it did
(through the same checks), so the run's own configuration replays to a difference of 0 to the
recorded estimate; a recorded change of a gain given on the command line replaces it from that
sample on. ``--no-recorded-changes`` keeps the given tuning for the whole bag.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from barrel_ros.bag.errors import BagError
from barrel_ros.cli.arguments import SETTLE_ARG, ArgumentParser, fail, number_list
from barrel_ros.core import contract
from barrel_ros.core.analysis.observer_accuracy import SETTLE, ObserverAccuracy, observer_accuracy
from barrel_ros.core.analysis.report import text_table
from barrel_ros.core.config import build_section, param_info
from barrel_ros.core.control.observer import ExtendedStateObserver, ObserverParams
from barrel_ros.core.control.presets import ControllerPreset, load_preset
from barrel_ros.core.control.tuning import DesignBounds, TuningChange, observer_tuning
from barrel_ros.core.errors import BarrelError
from barrel_ros.core.rig.params import load_rig_parameters
from barrel_ros.core.units import DEG_PER_RAD

if TYPE_CHECKING:
    from barrel_ros.bag.dataset import RunData

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class ReplayResult:
    """One observer configuration replayed over a bag.

    Attributes:
        params: The observer tuning used.
        estimate: N×4 estimates ξ̂1, ξ̂2, ξ̂3, d̂ (NaN on samples without a measurement).
        accuracy: Errors after the settling time.
        recorded_difference: max |estimate − recorded estimate| per column (``None`` if the
            bag has no estimate).
    """

    params: ObserverParams
    estimate: FloatArray
    accuracy: ObserverAccuracy
    recorded_difference: tuple[float, ...] | None


def replay_observer(run: RunData, params: ObserverParams, preset: ControllerPreset, *,
                    settle: float = SETTLE, changes: Sequence[TuningChange] = ()
                    ) -> ReplayResult:
    """Feed the run's encoder and pressures through an observer with ``params``.

    Samples with a missing angle or pressure are skipped (the observer holds its state; its
    estimate there is NaN); the observer's prediction spans them and every index gap (the
    rig's dropped frames), as the observer node's does. ``changes`` (the run's observer
    changes) apply before the first sample at or after their index, as in the node.

    Raises:
        BagError: If the run has no pressure streams, or a change is one the observer node
            would refuse.
    """
    if run.pressure_a is None or run.pressure_b is None:
        missing = [t.name for t, p in ((contract.PRESSURE_A, run.pressure_a),
                                       (contract.PRESSURE_B, run.pressure_b)) if p is None]
        msg = (f'{run.path}: missing {missing}: the observer needs both port pressures; '
               'still analysable: tracking (analyze) if the bag has the reference')
        raise BagError(msg)
    obs = ExtendedStateObserver(params, preset.plant, sample_time=run.sample_period)
    tuning = observer_tuning(params, DesignBounds.for_preset(preset, math.inf))
    pending = sorted(changes, key=lambda c: c.index)
    est = np.full((len(run), 4), np.nan)
    y, pa, pb = run.angle, run.pressure_a, run.pressure_b
    ok = np.isfinite(y) & np.isfinite(pa) & np.isfinite(pb)
    index = run.index
    previous: int | None = None
    for k in np.flatnonzero(ok):
        while pending and pending[0].index <= run.index[k]:
            change = pending.pop(0)
            reason = tuning.stage(change.values)
            if reason:
                raise BagError(f'{run.path}: recorded observer change at sample '
                               f'{change.index}: {reason}')
            tuning.take(change.index)
            obs.retune(tuning.section('observer'))
        periods = 1 if previous is None else max(1, int(index[k] - index[previous]))
        previous = int(k)
        e = obs.update(float(y[k]), float(pa[k]), float(pb[k]), periods)
        est[k] = (e.position, e.velocity, e.acceleration, e.disturbance)
    tr = run.truth
    acc = observer_accuracy(
        run.time, y, est, settle=settle, true_angle=None if tr is None else tr['theta'],
        true_velocity=None if tr is None else tr['omega'],
        true_acceleration=None if tr is None else tr['alpha'],
        true_disturbance=None if tr is None else tr['disturbance'])
    diff = None
    if run.estimate is not None:
        d = np.abs(est - run.estimate)
        diff = tuple(float(np.nanmax(d[:, i])) if np.isfinite(d[:, i]).any() else math.nan
                     for i in range(4))
    return ReplayResult(params, est, acc, diff)


def observer_grid(base: ObserverParams, *, omega0: list[float] | None,
                  levant_gain: list[float] | None,
                  pressure_cutoff: list[float] | None) -> list[ObserverParams]:
    """Every combination of the overrides on ``base``, validated against the parameter specs.

    Raises:
        ParameterError: If a value is out of its range (naming ``observer.<key>``).
    """
    raw = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    grid = itertools.product(omega0 or [base.omega0], levant_gain or [base.levant_gain],
                             pressure_cutoff or [base.pressure_cutoff])
    return [build_section(ObserverParams, {**raw, 'omega0': w, 'levant_gain': lg,
                                           'pressure_cutoff': c}, 'observer')
            for w, lg, c in grid]


def _preset(run: RunData, name: str | None, rig_params: Path | None) -> ControllerPreset:
    from barrel_ros.core.control.design import nominal_plant  # noqa: PLC0415 (numba: once a bag is read)

    path: str | None = str(rig_params) if rig_params else None
    if path is None and run.config is not None and run.config.rig_params \
            and Path(run.config.rig_params).is_file():
        path = run.config.rig_params
    plant = nominal_plant(load_rig_parameters(path))
    source = name or (run.config.preset if run.config is not None else 'tuned')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return load_preset(source, plant=plant)


_SCALE = {'rad': (DEG_PER_RAD, '°'), 'rad/s': (DEG_PER_RAD, '°/s'), 'rad/s^2': (1.0, 'rad/s²')}


def result_row(r: ReplayResult) -> dict[str, Any]:
    """One row of the report (SI tuning; errors as RMS in degrees / rad/s²)."""
    row: dict[str, Any] = {'omega0_rad_s': r.params.omega0,
                           'levant_gain_rad_s3': r.params.levant_gain,
                           'pressure_cutoff_rad_s': r.params.pressure_cutoff}
    for c in r.accuracy.channels:
        k, unit = _SCALE.get(c.unit, (1.0, c.unit))
        row[c.name] = {'rms': c.rms * k if math.isfinite(c.rms) else None,
                       'max_abs': c.max_abs * k if math.isfinite(c.max_abs) else None,
                       'mean': c.mean * k if math.isfinite(c.mean) else None, 'unit': unit,
                       'samples': c.samples}
    if r.recorded_difference is not None:
        row['max_difference_to_recorded'] = [v if math.isfinite(v) else None
                                             for v in r.recorded_difference]
    return row


def _cell(row: dict[str, Any], name: str) -> str:
    v = row.get(name, {}).get('rms')
    return '—' if v is None else f'{v:.4g}'


def _grid(option: str, name: str) -> Callable[[str], list[float]]:
    """``option``: one value or a comma-separated list, each in the observer's declared range."""
    return number_list(option, param_info(ObserverParams, name))


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments (an error: one line naming the option, exit status 2)."""
    parser = ArgumentParser(prog='replay_offline', description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', type=Path, help='rosbag2 MCAP directory or .mcap file')
    parser.add_argument('--preset', help="preset name or YAML (default: the run's, else tuned)")
    parser.add_argument('--omega0', type=_grid('--omega0', 'omega0'),
                        help='observer bandwidth ω0 [rad/s], or a list a,b,c')
    parser.add_argument('--levant-gain', type=_grid('--levant-gain', 'levant_gain'),
                        help='Levant gain L [rad/s³], or a list')
    parser.add_argument('--pressure-cutoff', type=_grid('--pressure-cutoff', 'pressure_cutoff'),
                        help='port-pressure low-pass [rad/s] (0 = off), or a list')
    parser.add_argument('--rig-params', type=Path, help='rig parameter YAML (nominal model)')
    parser.add_argument('--settle', type=SETTLE_ARG, default=SETTLE,
                        help=f'start-up excluded from the errors [s], 0 … 86400 '
                        f'(default {SETTLE})')
    parser.add_argument('--no-recorded-changes', action='store_true',
                        help="ignore the run's live observer changes (ros2 param set)")
    parser.add_argument('--json', type=Path, help='write the results as JSON to this file')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    # the bag reader (rosbags' type stores, about half a second) only once the arguments
    # are good, so that --help and a refused option answer at once
    from barrel_ros.bag.dataset import load_run  # noqa: PLC0415

    try:
        run = load_run(args.bag)
        preset = _preset(run, args.preset, args.rig_params)
        grid = observer_grid(preset.observer, omega0=args.omega0,
                             levant_gain=args.levant_gain, pressure_cutoff=args.pressure_cutoff)
        changes = [] if args.no_recorded_changes else [
            e.change for e in run.tuning if e.node == 'observer']
        results = [replay_observer(run, p, preset, settle=args.settle, changes=changes)
                   for p in grid]
        rows = [result_row(r) for r in results]
        if args.json:
            doc = {'bag': str(run.path), 'preset': preset.name,
                   'ground_truth': run.truth is not None, 'settle_s': args.settle,
                   'recorded_changes': [{'sample': c.index, 'values': dict(c.values)}
                                        for c in changes],
                   'results': rows}
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(doc, indent=2, allow_nan=False) + '\n')
    except (BarrelError, OSError) as err:
        return fail('replay_offline', str(err))
    except KeyboardInterrupt:
        fail('replay_offline', 'interrupted')
        return 130
    for note in run.warnings:
        print(f'replay_offline: warning: {note}', file=sys.stderr)
    if run.timing.missed_encoder:
        print(f'replay_offline: note: {run.timing.missed_encoder} encoder gaps: the '
              "observer's prediction spans them", file=sys.stderr)
    for c in changes:
        values = ', '.join(f'{k} = {v:.6g}' for k, v in c.values.items())
        print(f'replay_offline: applying the recorded change at sample {c.index}: {values}')
    truth = run.truth is not None
    print(f'{run.title()}: preset {preset.name}, {len(run)} samples; errors RMS after '
          f'{args.settle:g} s' + ('' if truth else ' (no ground truth: innovation and '
                                                     'roughness only)'))
    names = (['position', 'velocity', 'acceleration', 'disturbance'] if truth else []) + [
        'innovation', 'acceleration_roughness']
    header = ['ω0 [rad/s]', 'L [rad/s³]', 'ωc [rad/s]',
              *[f'{n} [{rows[0][n]["unit"]}]' for n in names]]
    if results[0].recorded_difference is not None:
        header.append('max|Δ recorded ξ̂2| [°/s]')
    body = []
    for r, row in zip(results, rows, strict=True):
        cells = [f'{r.params.omega0:g}', f'{r.params.levant_gain:.4g}',
                 f'{r.params.pressure_cutoff:g}', *[_cell(row, n) for n in names]]
        if r.recorded_difference is not None:
            cells.append(f'{r.recorded_difference[1] * DEG_PER_RAD:.3g}')
        body.append(cells)
    print(text_table(header, body))
    if truth and len(results) > 1:
        best = min(range(len(rows)), key=lambda i: rows[i]['velocity']['rms'] or math.inf)
        p = results[best].params
        print(f'lowest velocity error: ω0 = {p.omega0:g} rad/s, L = {p.levant_gain:.4g} rad/s³, '
              f'ωc = {p.pressure_cutoff:g} rad/s')
    if args.json:
        print(f'results: {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
