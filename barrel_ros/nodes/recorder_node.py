"""``recorder``: the contract's recorded topics into a rosbag2 MCAP bag (metadata v9).

Subscribes to every recorded contract topic as serialized CDR (``raw=True``) and appends the
bytes unchanged with :class:`~barrel_ros.bag.writer.BagWriter` (explicit QoS per topic from the
contract). The bag timestamp of a per-sample message (and of diagnostics) is its header stamp,
so a lockstep bag is identical from run to run and aligns with the offline loop's; headerless
messages (valve command, run config) get the receive time on the node's clock.

The pending MCAP chunk is flushed every ``flush_period`` seconds (wall clock), so a hard kill
loses at most about that much; SIGINT/SIGTERM drain what DDS still holds, then finalise the bag
(summary, chunk index, ``metadata.yaml``).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, String

from barrel_ros.bag.errors import BagError
from barrel_ros.bag.writer import BagWriter
from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.nodes import conversions as cv
from barrel_ros.nodes import runtime
from barrel_ros.nodes.runtime import ERROR, OK

USAGE = """usage: recorder --ros-args -p bag:=DIR [-p flush_period:=1.0]

Records every recorded topic of the contract into a new rosbag2 MCAP bag DIR (must not exist).
Finalises the bag on SIGINT/SIGTERM."""

MSG_TYPES: dict[str, Any] = {
    'sensor_msgs/msg/JointState': JointState,
    'sensor_msgs/msg/FluidPressure': FluidPressure,
    'std_msgs/msg/Float64': Float64,
    'std_msgs/msg/String': String,
    'diagnostic_msgs/msg/DiagnosticArray': DiagnosticArray,
}
_STAMPED = {'sensor_msgs/msg/JointState', 'sensor_msgs/msg/FluidPressure',
            'diagnostic_msgs/msg/DiagnosticArray'}
#: Subscriber history depth: the recorder must never drop a sample while it catches up.
DEPTH = 5000


@dataclasses.dataclass(frozen=True)
class RecorderSettings:
    """Numeric parameters of the recorder.

    Attributes:
        flush_period: Chunk flush period (wall clock) [s].
        drain_quiet: On stop, record until nothing arrived for this long [s].
        drain_timeout: On stop, longest drain [s].
    """

    flush_period: float = spec(1.0, 's', (0.05, 60.0), 'designed',
                               'Close the pending MCAP chunk this often (wall clock)')
    drain_quiet: float = spec(0.3, 's', (0.01, 10.0), 'designed',
                              'On stop: keep recording until no sample or command arrived '
                              'for this long')
    drain_timeout: float = spec(10.0, 's', (0.0, 600.0), 'designed',
                                'On stop: longest time spent draining')


class RecorderNode(runtime.SuiteNode):
    """The recorder node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('recorder')
        bag = runtime.declare_string(self, 'bag', '', 'Bag directory to create (must not exist)')
        if not bag:
            raise runtime.StartupError('recorder: parameter "bag" is required: '
                                       '--ros-args -p bag:=bags/<name>')
        settings = RecorderSettings(**runtime.declare_section(self, RecorderSettings))
        self.flush_period = settings.flush_period
        self.drain_quiet = settings.drain_quiet
        self.drain_timeout = settings.drain_timeout
        try:
            self.writer = BagWriter(bag)
            self.writer.open()
        except BagError as err:
            raise runtime.StartupError(f'recorder: {err}') from err
        self.bag = bag
        self.received = 0
        self._last_rx = time.monotonic()
        subs = []
        for topic in contract.RECORDED:
            qos = cv.qos_profile(topic.qos, depth=max(topic.qos.depth, DEPTH)
                                 if topic.per_sample or topic is contract.VALVE_COMMAND
                                 or topic is contract.DIAGNOSTICS else topic.qos.depth)
            sub = self.create_subscription(MSG_TYPES[topic.msgtype], topic.name,
                                           self._writer_for(topic), qos, raw=True)
            if topic is not contract.DIAGNOSTICS:
                subs.append((topic, sub))
        self.diag = runtime.Diagnostics(self, 'barrel_ros/recorder')
        self.setup_links(self.diag, [], subs)
        self.diag.refresh = self._refresh
        self.create_timer(self.flush_period, self._flush,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diag.set(OK, f'recording to {bag}', publish_now=True)
        self.get_logger().info(f'recording {len(contract.RECORDED)} topics to {bag}')

    def _writer_for(self, topic: contract.Topic) -> Any:
        name = topic.name
        stamped = topic.msgtype in _STAMPED
        write = self.writer.write
        clock = self.get_clock()

        def callback(data: bytes) -> None:
            stamp = cv.raw_stamp_ns(data) if stamped else None
            if stamp is None:
                stamp = clock.now().nanoseconds
            try:
                write(name, stamp, data)
            except BagError as err:
                raise runtime.RunError(f'recorder: {err}') from err
            self.received += 1
            if name != contract.DIAGNOSTICS.name:
                self.running = stamped or self.running
                self._last_rx = time.monotonic()

        return callback

    def _refresh(self) -> None:
        self.diag.values = {'bag': self.bag, 'messages': str(self.received),
                            **{t: str(n) for t, n in self.writer.counts.items()}}

    def _flush(self) -> None:
        try:
            self.writer.flush()
        except OSError as err:
            self.diag.set(ERROR, f'cannot write {self.bag}: {err}')
            self.finish(runtime.EXIT_FAILURE, f'recorder: cannot write {self.bag}: {err}')

    def drain(self, executor: Any) -> None:
        """Keep taking messages until DDS has delivered everything that is queued."""
        deadline = time.monotonic() + self.drain_timeout
        self._last_rx = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - self._last_rx < self.drain_quiet:
            executor.spin_once(timeout_sec=0.05)

    def on_shutdown(self) -> None:
        """Finalise the bag."""
        self.writer.close()
        counts = ', '.join(f'{t} {n}' for t, n in self.writer.counts.items())
        self.get_logger().info(f'bag finalised: {self.bag} ({counts})')


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``recorder`` executable."""
    return runtime.run(RecorderNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
