"""``simulate``: the closed loop in one process, as fast as it runs, recorded to an MCAP bag.

Runs plant + observer + controller + trajectory offline and writes a rosbag2 MCAP bag
(metadata v9, explicit QoS) with exactly the topics and types the ROS suite records, then
prints the tracking summary. The same seed gives the same bag contents.

``--seed`` and ``--duration`` take the ranges the nodes declare for the same run parameters
(seed 0 … 2³¹−1; duration 0 … 86400 s, 0 = the trajectory's own). Before anything is written
the run is checked to fit: its arrays in the memory available and its bag on the disk. A sine
run no longer than its blend-in is summarised whole, with a warning (as ``analyze`` does).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
import shutil
import sys
from pathlib import Path

from barrel_ros.bag.errors import BagError
from barrel_ros.cli.arguments import ArgumentParser, RunArguments, fail, field_number
from barrel_ros.core.config import build_section, load_yaml
from barrel_ros.core.control.presets import CONTROLLERS
from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS
from barrel_ros.core.errors import BarrelError
from barrel_ros.core.run_config import RunConfig

#: Memory a run holds per sample [bytes]: the loop's 17 float64 columns (136 B) and the summary's
#: working arrays; measured (tracemalloc peak, 30 s vs 60 s sine) 198 B, so a 60 % margin.
MEMORY_BYTES_PER_SAMPLE = 320
#: Bag size per sample [bytes] (uncompressed MCAP; measured about 1.24 kB).
BAG_BYTES_PER_SAMPLE = 1300
#: Share of the available memory a run may take.
MEMORY_SHARE = 0.8
#: Fewest samples a run needs for its summary.
MIN_SAMPLES = 2


@dataclasses.dataclass(frozen=True)
class Resources:
    """What a run needs and what the machine has [bytes] (``None``: unknown here)."""

    samples: int
    memory: int
    disk: int
    memory_available: int | None
    disk_free: int | None


def memory_available() -> int | None:
    """Memory available to a new allocation [bytes]: ``MemAvailable`` of /proc/meminfo."""
    try:
        text = Path('/proc/meminfo').read_text(encoding='ascii')
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith('MemAvailable:'):
            return int(line.split()[1]) * 1024
    return None


def disk_free(path: Path) -> int | None:
    """Free space [bytes] on the file system that will hold ``path``."""
    probe = path.resolve()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        return shutil.disk_usage(probe).free
    except OSError:
        return None


def resources(samples: int, bag: Path) -> Resources:
    """The memory and disk a run of ``samples`` recorded to ``bag`` needs, and what there is."""
    return Resources(samples, samples * MEMORY_BYTES_PER_SAMPLE, samples * BAG_BYTES_PER_SAMPLE,
                     memory_available(), disk_free(bag))


def check_resources(r: Resources, duration: float, sample_period: float) -> None:
    """Refuse a run that is too short to summarise or would not fit.

    Raises:
        BarrelError: Naming ``--duration``, what the run needs and what the machine has.
    """
    gib = 2.0**30
    if r.samples < MIN_SAMPLES:
        msg = (f'--duration {duration:g} s is {r.samples} sample(s) of '
               f'{sample_period * 1e3:g} ms: a run needs at least {MIN_SAMPLES} '
               f'({MIN_SAMPLES * sample_period:g} s)')
        raise BarrelError(msg)
    if r.memory_available is not None and r.memory > MEMORY_SHARE * r.memory_available:
        msg = (f'--duration {duration:g} s ({r.samples} samples) needs about '
               f'{r.memory / gib:.1f} GiB of memory, more than {MEMORY_SHARE:.0%} of the '
               f'{r.memory_available / gib:.1f} GiB available: give a shorter --duration')
        raise BarrelError(msg)
    if r.disk_free is not None and r.disk > r.disk_free:
        msg = (f'--duration {duration:g} s ({r.samples} samples) makes a bag of about '
               f'{r.disk / gib:.1f} GiB, more than the {r.disk_free / gib:.1f} GiB free there: '
               'give a shorter --duration or another --bag')
        raise BarrelError(msg)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments (an error: one line naming the option, exit status 2)."""
    parser = ArgumentParser(prog='simulate', description=__doc__.split('\n\n')[0])
    parser.add_argument('--trajectory', choices=tuple(TRAJECTORY_KINDS), default='ptp')
    parser.add_argument('--controller', choices=CONTROLLERS, default='smc')
    parser.add_argument('--preset', default='tuned', help='tuned, paper, or a preset YAML')
    parser.add_argument('--seed', type=field_number('--seed', RunArguments, 'seed'), default=0,
                        help='sensor noise seed, 0 … 2147483647')
    parser.add_argument('--duration', type=field_number('--duration', RunArguments, 'duration'),
                        help="run length [s], 0 … 86400 (default or 0: the trajectory's own)")
    parser.add_argument('--rig-params', type=Path, help='rig parameter YAML')
    parser.add_argument('--trajectory-params', type=Path,
                        help='YAML mapping of trajectory parameters (labelled units allowed)')
    parser.add_argument('--bag', type=Path, help='bag directory to create '
                        '(default: bags/<trajectory>_<controller>_<time>)')
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    # the run's machinery (numba, rosbags: about a second) only once the arguments are good,
    # so that --help and a refused option answer at once
    from barrel_ros.bag.offline import record_offline  # noqa: PLC0415
    from barrel_ros.core.analysis.report import summarize_run, summary_table  # noqa: PLC0415
    from barrel_ros.core.loop import ClosedLoop  # noqa: PLC0415

    stamp = datetime.datetime.now(tz=datetime.UTC).strftime('%Y%m%d_%H%M%S')
    bag = args.bag or Path('bags') / f'{args.trajectory}_{args.controller}_{stamp}'
    try:
        traj_params = load_yaml(args.trajectory_params) if args.trajectory_params else {}
        config = RunConfig(trajectory=args.trajectory, controller=args.controller,
                           preset=args.preset, seed=args.seed, trajectory_params=traj_params,
                           rig_params=str(args.rig_params) if args.rig_params else None,
                           duration=args.duration or None)
        probe = ClosedLoop(config)  # validates the configuration, counts the samples
        ts = probe.rig.sample_period
        duration = config.duration if config.duration is not None else (
            probe.trajectory.duration)
        check_resources(resources(probe.samples, bag), duration, ts)
        blend: float = build_section(TRAJECTORY_KINDS[config.trajectory], traj_params,
                              config.trajectory).blend_time
        result = record_offline(config, bag)
        summary = summarize_run(result.time, result.true_angle, result.reference_position,
                                result.reference_velocity, result.command,
                                trajectory=config.trajectory, blend_time=blend)
    except (BarrelError, BagError, OSError) as err:
        return fail('simulate', str(err))
    except KeyboardInterrupt:
        fail('simulate', f'interrupted; the bag {bag} holds the samples run so far')
        return 130
    for note in summary.warnings:
        print(f'simulate: warning: {note}', file=sys.stderr)
    n = len(result.time)
    print(f'{config.trajectory} / {config.controller} / {config.preset} / seed {config.seed}: '
          f'{n} samples ({n * ts:.1f} s)')
    print(summary_table(summary))
    print(f'bag: {bag}')
    return 0 if math.isfinite(summary.overall_max_abs) else 1


if __name__ == '__main__':
    sys.exit(main())
