"""``simulate``: the closed loop in one process, as fast as it runs, recorded to an MCAP bag.

Runs plant + observer + controller + trajectory offline and writes a rosbag2 MCAP bag
(metadata v9, explicit QoS) with exactly the topics and types the ROS suite records, then
prints the tracking summary. The same seed gives the same bag contents.
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
from pathlib import Path

from barrel_ros.bag.errors import BagError
from barrel_ros.bag.offline import record_offline
from barrel_ros.core.analysis.report import summarize_run, summary_table
from barrel_ros.core.config import load_yaml
from barrel_ros.core.errors import BarrelError
from barrel_ros.core.loop import CONTROLLERS, RunConfig


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments."""
    parser = argparse.ArgumentParser(prog='simulate', description=__doc__)
    parser.add_argument('--trajectory', choices=('ptp', 'sine', 'multisine'), default='ptp')
    parser.add_argument('--controller', choices=CONTROLLERS, default='smc')
    parser.add_argument('--preset', default='tuned', help='tuned, paper, or a preset YAML')
    parser.add_argument('--seed', type=int, default=0, help='sensor noise seed')
    parser.add_argument('--duration', type=float, help='run length [s] (default: trajectory)')
    parser.add_argument('--rig-params', type=Path, help='rig parameter YAML')
    parser.add_argument('--trajectory-params', type=Path,
                        help='YAML mapping of trajectory parameters (labelled units allowed)')
    parser.add_argument('--bag', type=Path, help='bag directory to create '
                        '(default: bags/<trajectory>_<controller>_<time>)')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    stamp = datetime.datetime.now(tz=datetime.UTC).strftime('%Y%m%d_%H%M%S')
    bag = args.bag or Path('bags') / f'{args.trajectory}_{args.controller}_{stamp}'
    try:
        traj_params = load_yaml(args.trajectory_params) if args.trajectory_params else {}
        config = RunConfig(trajectory=args.trajectory, controller=args.controller,
                           preset=args.preset, seed=args.seed, trajectory_params=traj_params,
                           rig_params=str(args.rig_params) if args.rig_params else None,
                           duration=args.duration)
        result = record_offline(config, bag)
    except (BarrelError, BagError) as err:
        print(f'simulate: {err}', file=sys.stderr)
        return 2
    summary = summarize_run(result.time, result.true_angle, result.reference, result.command,
                            trajectory=config.trajectory)
    print(f'{config.trajectory} / {config.controller} / {config.preset} / seed {config.seed}: '
          f'{len(result.time)} samples ({result.time[-1] + result.time[1]:.1f} s)')
    print(summary_table(summary))
    print(f'bag: {bag}')
    return 0 if math.isfinite(summary.overall_max_abs) else 1


if __name__ == '__main__':
    sys.exit(main())
