"""``wait_for_rig``: wait (bounded) until the rig's sensor topics deliver samples (HIL).

Subscribes to the encoder and both pressure topics and returns 0 as soon as one valid message
of each has arrived; after ``--timeout`` seconds it prints which topics are silent and how to
check the link (domain id, discovery range), and returns 3.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import FluidPressure, JointState

from barrel_ros.cli.arguments import ArgumentParser, field_number
from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.nodes.conversions import qos_profile
from barrel_ros.nodes.runtime.exits import StartupError
from barrel_ros.nodes.runtime.transport import configure_transport

#: Exit status when the rig did not show up in time.
EXIT_TIMEOUT = 3


@dataclasses.dataclass(frozen=True)
class WaitArguments:
    """The options of ``wait_for_rig``.

    Attributes:
        timeout: Longest wait for the rig's first samples [s].
    """

    timeout: float = spec(10.0, 's', (0.0, 3600.0), 'designed',
                          "Longest wait for the rig's first samples")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``wait_for_rig [--timeout S]``."""
    parser = ArgumentParser(prog='wait_for_rig', description=__doc__.split('\n')[0])
    parser.add_argument('--timeout', type=field_number('--timeout', WaitArguments, 'timeout'),
                        default=10.0, help='seconds, 0 … 3600 (default 10)')
    args = parser.parse_args(argv)
    try:
        configure_transport()  # the rig is reached as the nodes will reach it
    except StartupError as err:
        print(f'error: {err}', file=sys.stderr)
        return err.exit_code
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('wait_for_rig')
    seen: set[str] = set()

    def got(name: str, valid: bool) -> None:
        if valid:
            seen.add(name)

    def on_encoder(msg: JointState) -> None:
        got(contract.ENCODER.name, len(msg.position) > 0 and math.isfinite(msg.position[0]))

    def on_pressure_a(msg: FluidPressure) -> None:
        got(contract.PRESSURE_A.name, math.isfinite(msg.fluid_pressure))

    def on_pressure_b(msg: FluidPressure) -> None:
        got(contract.PRESSURE_B.name, math.isfinite(msg.fluid_pressure))

    node.create_subscription(JointState, contract.ENCODER.name, on_encoder,
                             qos_profile(contract.ENCODER.qos))
    node.create_subscription(FluidPressure, contract.PRESSURE_A.name, on_pressure_a,
                             qos_profile(contract.PRESSURE_A.qos))
    node.create_subscription(FluidPressure, contract.PRESSURE_B.name, on_pressure_b,
                             qos_profile(contract.PRESSURE_B.qos))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    wanted = {t.name for t in (contract.ENCODER, contract.PRESSURE_A, contract.PRESSURE_B)}
    deadline = time.monotonic() + args.timeout
    try:
        while seen != wanted and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        try_shutdown()
    if seen == wanted:
        print('wait_for_rig: the rig is publishing '
              f'{", ".join(sorted(wanted))}', file=sys.stderr)
        return 0
    silent = sorted(wanted - seen)
    print(f'wait_for_rig: no data from the rig on {silent} within {args.timeout:g} s; check '
          'that the rig driver runs, that ROS_DOMAIN_ID matches it, and that '
          'ROS_AUTOMATIC_DISCOVERY_RANGE reaches it (SUBNET for a rig on the network)',
          file=sys.stderr)
    return EXIT_TIMEOUT


if __name__ == '__main__':
    sys.exit(main())
