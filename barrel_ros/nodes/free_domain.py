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
import random
import sys
import time
from collections.abc import Sequence

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

#: Exit status when no free domain was found.
EXIT_NONE_FREE = 1
#: Exit status for bad arguments.
EXIT_USAGE = 2
#: The range of domain ids usable with the default Fast DDS port mapping.
DOMAIN_RANGE = (0, 232)


def _range(text: str) -> tuple[int, int]:
    low, sep, high = text.partition('-')
    try:
        lo, hi = int(low), int(high if sep else low)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not a range LOW-HIGH of integers') from err
    if not DOMAIN_RANGE[0] <= lo <= hi <= DOMAIN_RANGE[1]:
        msg = f'{text!r}: need {DOMAIN_RANGE[0]} ≤ LOW ≤ HIGH ≤ {DOMAIN_RANGE[1]}'
        raise argparse.ArgumentTypeError(msg)
    return lo, hi


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number of seconds') from err
    if not 0.05 <= value <= 10.0:
        raise argparse.ArgumentTypeError(f'{text!r}: must be within [0.05, 10] s')
    return value


def _tries(text: str) -> int:
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from err
    if not 1 <= value <= 233:
        raise argparse.ArgumentTypeError(f'{text!r}: must be within [1, 233]')
    return value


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
    parser = argparse.ArgumentParser(prog='free_domain', description=__doc__.split('\n')[0])
    parser.add_argument('--candidates', type=_range, default=(10, 100),
                        help='domain ids to draw from, LOW-HIGH (default 10-100)')
    parser.add_argument('--listen', type=_seconds, default=1.0,
                        help='seconds to watch each domain for nodes (default 1)')
    parser.add_argument('--tries', type=_tries, default=8,
                        help='domains to try before giving up (default 8)')
    parser.add_argument('--exclude', type=int, nargs='*', default=[],
                        help='domain ids not to take (e.g. locked by another launch)')
    args = parser.parse_args(argv)
    low, high = args.candidates
    pool = [d for d in range(low, high + 1) if d not in set(args.exclude)]
    random.SystemRandom().shuffle(pool)
    busy: list[str] = []
    for domain in pool[:args.tries]:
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
