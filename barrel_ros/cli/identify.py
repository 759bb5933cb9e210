"""``identify``: fit rig parameters to a bag's encoder and pressures, given its commands.

Re-simulates the rig open loop from the bag's recorded valve commands, window by window
(multiple shooting), and fits the chosen rig parameters (default: inertia, cylinder viscous and
Coulomb friction, internal leakage, valve flow gain and null leakage, entrained air, supply
relief) and the two pressure sensor offsets by least squares. Works on any contract bag, the
real rig's included (no ground truth needed). Writes into ``--out``:

* ``rig.yaml``: a complete rig file with the fitted values (``source: "identified from
  <bag>"``, their 95 % interval in a comment), the rest as in ``--rig-params``;
* ``identification.json`` and ``identification.md``: estimates, 95 % intervals, NRMSE per
  channel on the fitted windows and on the held-out last part of the bag, correlations;
* ``fit.png`` and ``validation.png``: measured against re-simulated signals.

Exit status: 0 when identified and the held-out NRMSE of every channel is within
``--max-nrmse``; 1 when identified but a channel is above it (the files are written: the model
does not reproduce this rig as well); 2 when refused: not a bag, no commands or pressures, or
too little excitation (the message names what is missing and the parameters it cannot
identify).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from barrel_ros.bag.dataset import load_run
from barrel_ros.bag.errors import BagError
from barrel_ros.cli.arguments import ArgumentParser, fail, field_number, number
from barrel_ros.core.config import ParamInfo
from barrel_ros.core.errors import BarrelError
from barrel_ros.core.identify.data import bag_name, identification_data
from barrel_ros.core.identify.fit import FitSettings, identify
from barrel_ros.core.identify.parameters import DEFAULT_KEYS, FITTABLE_KEYS, fit_parameters
from barrel_ros.core.identify.report import markdown, report_dict, rig_file_text
from barrel_ros.core.rig.params import load_rig_parameters

#: ``--max-nrmse``: largest held-out NRMSE of a channel for exit status 0 [1].
MAX_NRMSE = ParamInfo('1', 0.0, 1.0, 'issue 11', 'Largest held-out NRMSE per channel')
DEFAULT_MAX_NRMSE = 0.02


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments (an error: one line naming the option, exit status 2)."""
    parser = ArgumentParser(prog='identify', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', type=Path, help='rosbag2 MCAP directory or .mcap file')
    parser.add_argument('--rig-params', type=Path,
                        help='starting rig file (default: the built-in defaults, '
                             'config/rig.yaml); what is not fitted is kept from it')
    parser.add_argument('--params', default=','.join(DEFAULT_KEYS),
                        help='comma-separated dotted keys to fit (default: %(default)s); '
                             f'fittable: {", ".join(FITTABLE_KEYS)}')
    parser.add_argument('--no-offsets', action='store_true',
                        help='do not fit the pressure sensor offsets (take them as zero)')
    parser.add_argument('--window', type=field_number('--window', FitSettings, 'window'),
                        default=FitSettings().window, help='window length [s], 0.2 … 10')
    parser.add_argument('--validation-share', default=FitSettings().validation_share,
                        type=field_number('--validation-share', FitSettings,
                                          'validation_share'),
                        help='share of the windows held out (the last), 0 … 0.8')
    parser.add_argument('--max-uncertainty', default=FitSettings().max_uncertainty,
                        type=field_number('--max-uncertainty', FitSettings, 'max_uncertainty'),
                        help='refuse a parameter whose 95 %% interval the bag cannot make '
                             'narrower than this share of its value (default %(default)s)')
    parser.add_argument('--max-evaluations', default=FitSettings().max_evaluations,
                        type=field_number('--max-evaluations', FitSettings, 'max_evaluations'),
                        help='most optimiser evaluations (default %(default)s)')
    parser.add_argument('--workers', default=FitSettings().workers,
                        type=field_number('--workers', FitSettings, 'workers'),
                        help='threads for the Jacobian (default %(default)s)')
    parser.add_argument('--max-nrmse', type=number('--max-nrmse', MAX_NRMSE),
                        default=DEFAULT_MAX_NRMSE,
                        help='held-out NRMSE per channel for exit status 0 (default 0.02)')
    parser.add_argument('--out', type=Path, help='output directory '
                        '(default: out/identify/<bag>)')
    parser.add_argument('--no-figures', action='store_true', help='write no PNG figures')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    keys = tuple(k.strip() for k in args.params.split(',') if k.strip())
    settings = FitSettings(keys=keys, window=args.window,
                           validation_share=args.validation_share,
                           max_uncertainty=args.max_uncertainty,
                           max_evaluations=args.max_evaluations,
                           fit_offsets=not args.no_offsets, workers=args.workers)

    def say(line: str) -> None:
        if not args.quiet:
            print(f'identify: {line}', file=sys.stderr)

    try:
        params = load_rig_parameters(args.rig_params)
        fit_parameters(params, keys)  # an unknown key is refused before the bag is read
        run = load_run(args.bag)
        for note in run.warnings:
            say(f'warning: {note}')
        data = identification_data(run, params)
        result = identify(data, params, settings, progress=say)
        out = args.out or Path('out') / 'identify' / bag_name(str(args.bag))
        out.mkdir(parents=True, exist_ok=True)
        (out / 'rig.yaml').write_text(rig_file_text(result), encoding='utf-8')
        (out / 'identification.json').write_text(
            json.dumps(report_dict(result), indent=2, allow_nan=True) + '\n', encoding='utf-8')
        text = markdown(result)
        (out / 'identification.md').write_text(text, encoding='utf-8')
        if not args.no_figures:
            from barrel_ros.viz.identify import identification_figures  # noqa: PLC0415

            identification_figures(result, out)
    except (BarrelError, BagError, OSError) as err:
        return fail('identify', str(err))
    print(text, end='')
    print(f'written: {out}/rig.yaml, identification.json, identification.md'
          + ('' if args.no_figures else ', fit.png, validation.png'))
    worst = max(result.nrmse_validation.values(), default=0.0)
    if worst > args.max_nrmse:
        print(f'identify: held-out NRMSE {100 * worst:.2f} % exceeds --max-nrmse '
              f'{100 * args.max_nrmse:.2f} %', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
