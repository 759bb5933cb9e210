"""``compare``: two or more bags side by side, in the paper's form.

The first bag is the baseline; every other bag is compared with it figure by figure, e.g.
``descending max error 6.42° → 1.86°, 71 % better`` (improvement on magnitudes: a most-negative
error closer to zero is better). PTP runs are compared per phase (ascending and descending
max |e|, steady error after each), sines on the signed error range and RMS after the blend-in;
effort and chattering for all. Writes the table as JSON and an overlaid tracking-error figure
(``error_overlay.png``) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from barrel_ros.cli.arguments import BLEND, ArgumentParser, fail
from barrel_ros.core.analysis.comparison import improvement, phrase
from barrel_ros.core.analysis.report import text_table
from barrel_ros.core.analysis.run_analysis import Analysis, analyze_run_data
from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS
from barrel_ros.core.errors import BarrelError

if TYPE_CHECKING:
    from barrel_ros.bag.dataset import RunData

#: (key of Analysis.paper_figures, label, unit, digits, PTP only).
FIGURES: tuple[tuple[str, str, str, int, bool], ...] = (
    ('ascending_max_deg', 'ascending max error', '°', 2, True),
    ('steady_after_ascent_deg', 'steady error after ascent', '°', 3, True),
    ('descending_max_deg', 'descending max error', '°', 2, True),
    ('steady_after_descent_deg', 'steady error after descent', '°', 3, True),
    ('error_min_deg', 'most negative error', '°', 2, False),
    ('error_max_deg', 'most positive error', '°', 2, False),
    ('rms_deg', 'RMS error', '°', 3, False),
    ('max_abs_deg', 'max |error|', '°', 2, False),
    ('u_rms_V', 'RMS control voltage', ' V', 2, False),
    ('tv_rate_V_per_s', 'control total variation', ' V/s', 1, False),
)


def label_of(a: Analysis[RunData]) -> str:
    """Default column label: controller and preset, else the bag name."""
    c = a.run.config
    return f'{c.controller.upper()} ({c.preset})' if c is not None else a.run.name


def comparison(analyses: list[Analysis[RunData]], labels: list[str]) -> dict[str, Any]:
    """The comparison document: per figure the values and the improvement vs the first bag."""
    ptp = all(a.trajectory == 'ptp' for a in analyses)
    figs = [a.paper_figures() for a in analyses]
    rows = []
    for key, label, unit, digits, ptp_only in FIGURES:
        if ptp_only and not ptp:
            continue
        values = [f[key] for f in figs]
        rows.append({
            'figure': key, 'label': label, 'unit': unit.strip(),
            'values': [None if not math.isfinite(v) else v for v in values],
            'improvement_pct': [None if math.isnan(p) else p for p in
                                (improvement(values[0], v) for v in values[1:])],
            'phrases': [phrase(label, values[0], v, unit=unit, digits=digits)
                        for v in values[1:]]})
    return {'baseline': labels[0], 'labels': labels,
            'bags': [str(a.run.path) for a in analyses],
            'trajectories': [a.trajectory for a in analyses], 'rows': rows}


def table_text(doc: dict[str, Any]) -> str:
    """The side-by-side table: values, and for each non-baseline bag its change in %."""
    labels: list[str] = doc['labels']
    header = ['figure', *labels]
    out_rows = []
    for row in doc['rows']:
        cells = [f"{row['label']} [{row['unit']}]"]
        for i, v in enumerate(row['values']):
            text = '—' if v is None else f'{v:.3f}'
            if i:
                pct = row['improvement_pct'][i - 1]
                text += '' if pct is None else f' ({pct:+.0f} %)'
            cells.append(text)
        out_rows.append(cells)
    return text_table(header, out_rows)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments (an error: one line naming the option, exit status 2)."""
    parser = ArgumentParser(prog='compare', description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', type=Path, nargs='+',
                        help='two or more bags; the first is the baseline')
    parser.add_argument('--labels', help='comma-separated column labels (default: controller)')
    parser.add_argument('--out', type=Path, help='output directory (default: out/compare)')
    parser.add_argument('--trajectory', choices=tuple(TRAJECTORY_KINDS),
                        help='trajectory kind for bags without a run configuration')
    parser.add_argument('--blend', type=BLEND, help='start-up excluded from sines [s], 0 … 600')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    # the bag reader (rosbags' type stores, about half a second) only once the arguments
    # are good, so that --help and a refused option answer at once
    from barrel_ros.bag.dataset import load_run  # noqa: PLC0415

    if len(args.bags) < 2:
        return fail('compare', 'give at least two bags (the first is the baseline)')
    try:
        analyses = [analyze_run_data(load_run(b), trajectory=args.trajectory, blend=args.blend)
                    for b in args.bags]
        labels = (args.labels.split(',') if args.labels else [label_of(a) for a in analyses])
        if len(labels) != len(analyses):
            return fail('compare', f'--labels gives {len(labels)} labels for {len(analyses)} '
                                   'bags; give one per bag, comma-separated')
        if len(set(labels)) != len(labels):
            labels = [f'{lab} [{a.run.name}]' for lab, a in zip(labels, analyses, strict=True)]
        if len(set(labels)) != len(labels):
            labels = [f'{lab} #{i + 1}' for i, lab in enumerate(labels)]
        from barrel_ros.viz.run import error_overlay  # noqa: PLC0415 (matplotlib, once needed)

        doc = comparison(analyses, labels)
        out = args.out or Path('out') / 'compare'
        figure = error_overlay([a.run for a in analyses], labels, out / 'error_overlay.png')
        doc['figure'] = str(figure)
        (out / 'comparison.json').write_text(json.dumps(doc, indent=2, allow_nan=False) + '\n')
    except (BarrelError, OSError) as err:
        return fail('compare', str(err))
    except KeyboardInterrupt:
        fail('compare', 'interrupted')
        return 130
    kinds = sorted({a.trajectory for a in analyses})
    if len(kinds) > 1:
        print(f'compare: warning: the bags run different trajectories {kinds}: per-phase '
              'figures are omitted', file=sys.stderr)
    for a in analyses:
        for note in (*a.run.warnings, *a.warnings):
            print(f'compare: warning: {a.run.name}: {note}', file=sys.stderr)
    print(f'baseline: {labels[0]} ({analyses[0].run.path})')
    print(table_text(doc))
    for row in doc['rows']:
        for label, text in zip(labels[1:], row['phrases'], strict=True):
            print(f'  {label}: {text}' if len(labels) > 2 else f'  {text}')
    print(f'figure: {figure}')
    print(f'table: {out / "comparison.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
