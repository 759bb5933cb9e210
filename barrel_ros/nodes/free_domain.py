"""``free_domain``: print a ROS domain id on which no ROS node is seen (for barrel_launch).

Isolation of an emulated run must not rest on a random domain alone (two runs drawing the same
one mix their samples). For candidates in random order it joins the domain for ``--listen``
seconds with a node of its own and looks at the graph; the first domain on which it sees no
other node is printed on stdout (exit 0). If every try finds the domain in use, it says so on
stderr (exit 1). barrel_launch also locks the domain it takes (a lock file per domain), so two
launches on one machine cannot pick the same free domain at the same moment; and every node
stops if a second node of its run's names appears on its domain.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import sys
import time
from collections.abc import Sequence

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from barrel_ros.cli.arguments import ArgumentParser, field_number
from barrel_ros.core.config import spec
from barrel_ros.nodes.runtime.exits import StartupError
from barrel_ros.nodes.runtime.transport import configure_transport

#: Exit status when no free domain was found.
EXIT_NONE_FREE = 1
#: The range of domain ids usable with the default Fast DDS port mapping.
DOMAIN_RANGE = (0, 232)


@dataclasses.dataclass(frozen=True)
class ProbeArguments:
    """Numeric options of ``free_domain``.

    Attributes:
        listen: How long each domain is watched for nodes [s].
        tries: Domains tried before giving up [1].
    """

    listen: float = spec(1.0, 's', (0.05, 10.0), 'designed',
                         'Time each domain is watched for nodes')
    tries: int = spec(8, '1', (1, 233), 'designed', 'Domains tried before giving up',
                      integer=True)


def _range(text: str) -> tuple[int, int]:
    low, sep, high = text.partition('-')
    valid = (f'--candidates takes LOW-HIGH, whole numbers with {DOMAIN_RANGE[0]} ≤ LOW ≤ '
             f'HIGH ≤ {DOMAIN_RANGE[1]}')
    try:
        lo, hi = int(low), int(high if sep else low)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a range: {valid}') from None
    if not DOMAIN_RANGE[0] <= lo <= hi <= DOMAIN_RANGE[1]:
        raise argparse.ArgumentTypeError(f'{text} is out of range: {valid}')
    return lo, hi


def others_on(domain: int, listen: float) -> list[str]:
    """The names of the ROS nodes seen on ``domain`` within ``listen`` seconds."""
    context = Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node('barrel_domain_probe', context=context,
                                 start_parameter_services=False, enable_rosout=False)
        try:
            deadline = time.monotonic() + listen
            seen: list[str] = []
            while time.monotonic() < deadline and not seen:
                time.sleep(0.05)
                seen = [n for n, _ in node.get_node_names_and_namespaces()
                        if n != 'barrel_domain_probe']
            return seen
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``free_domain [--candidates LOW-HIGH] [--listen S] [--tries N]``."""
    parser = ArgumentParser(prog='free_domain', description=__doc__.split('\n')[0])
    parser.add_argument('--candidates', type=_range, default=(10, 100),
                        help='domain ids to draw from, LOW-HIGH (default 10-100)')
    parser.add_argument('--listen', type=field_number('--listen', ProbeArguments, 'listen'),
                        default=1.0, help='seconds to watch each domain for nodes (default 1)')
    parser.add_argument('--tries', type=field_number('--tries', ProbeArguments, 'tries'),
                        default=8, help='domains to try before giving up (default 8)')
    parser.add_argument('--exclude', type=_range, nargs='*', default=[],
                        help='domain ids (or LOW-HIGH ranges) not to take, e.g. locked ones')
    args = parser.parse_args(argv)
    try:
        configure_transport()  # the domain is probed as the nodes will use it
    except StartupError as err:
        print(f'error: {err}', file=sys.stderr)
        return err.exit_code
    low, high = args.candidates
    excluded = {d for lo, hi in args.exclude for d in range(lo, hi + 1)}
    pool = [d for d in range(low, high + 1) if d not in excluded]
    random.SystemRandom().shuffle(pool)
    busy: list[str] = []
    for domain in pool[:int(args.tries)]:
        seen = others_on(domain, args.listen)
        if not seen:
            print(domain)
            return 0
        busy.append(f'{domain} ({", ".join(sorted(set(seen))[:3])})')
    print(f'free_domain: no free ROS domain among {args.tries} tried in {low}-{high}: in use: '
          f'{"; ".join(busy) or "none left to try"}; give one with --domain', file=sys.stderr)
    return EXIT_NONE_FREE


if __name__ == '__main__':
    sys.exit(main())
