"""``recorder``: the contract's recorded topics into a rosbag2 MCAP bag (metadata v9).

Subscribes to every recorded contract topic as serialized CDR and appends the bytes unchanged
with :class:`~barrel_ros.bag.writer.BagWriter` (explicit QoS per topic from the contract).

**Batches.** The recorder is not on the control path, so no message wakes it: its subscriptions
are polled (:meth:`~barrel_ros.nodes.runtime.SuiteNode.create_polled_subscription`) and every
``batch_period`` it takes what DDS has queued on each topic (reliable, 5000 deep), sorts the
batch by log time and writes it. At 500 Hz that is one wake-up per batch instead of about four
per sample.

**Log times.** The bag timestamp of a per-sample message (and of diagnostics) is its header
stamp, so a lockstep bag is identical from run to run and aligns with the offline loop's.
Headerless messages (valve command, run config) get the time DDS received them (real time:
``received_timestamp`` of the message info, system clock = the node's ROS time), or in
lockstep the node's sim time when taken.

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

USAGE = """usage: recorder --ros-args -p bag:=DIR [-p flush_period:=1.0] [-p batch_period:=0.02]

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
        batch_period: Period of taking and writing queued messages (wall clock) [s].
        drain_quiet: On stop, record until nothing arrived for this long [s].
        drain_timeout: On stop, longest drain [s].
    """

    flush_period: float = spec(1.0, 's', (0.05, 60.0), 'designed',
                               'Close the pending MCAP chunk this often (wall clock)')
    batch_period: float = spec(0.02, 's', (0.001, 1.0), 'designed',
                               'Take and write what DDS has queued this often (wall clock)')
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
        self.batch_period = settings.batch_period
        self.drain_quiet = settings.drain_quiet
        self.drain_timeout = settings.drain_timeout
        try:
            self.writer = BagWriter(bag)
            self.writer.open()
        except BagError as err:
            raise runtime.StartupError(f'recorder: {err}') from err
        self.bag = bag
        self.received = 0
        self.lockstep = runtime.declare_string(
            self, 'mode', 'realtime', 'Time mode (lockstep: headerless messages get sim time)',
            choices=runtime.MODES) == 'lockstep'
        self._last_rx = time.monotonic()
        self._inputs: list[tuple[int, contract.Topic, bool, Any]] = []
        subs = []
        for order, topic in enumerate(contract.RECORDED):
            qos = cv.qos_profile(topic.qos, depth=max(topic.qos.depth, DEPTH)
                                 if topic.per_sample or topic is contract.VALVE_COMMAND
                                 or topic is contract.DIAGNOSTICS else topic.qos.depth)
            sub = self.create_polled_subscription(MSG_TYPES[topic.msgtype], topic.name, qos)
            self._inputs.append((order, topic, topic.msgtype in _STAMPED, sub))
            if topic is not contract.DIAGNOSTICS:
                subs.append((topic, sub))
        self.diag = runtime.Diagnostics(self, 'barrel_ros/recorder')
        self.setup_links(self.diag, [], subs)
        self.diag.refresh = self._refresh
        self.create_timer(self.flush_period, self._flush,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.deadline = time.monotonic() + self.batch_period
        self.diag.set(OK, f'recording to {bag}', publish_now=True)
        self.get_logger().info(f'recording {len(contract.RECORDED)} topics to {bag}')

    def on_deadline(self, now: float) -> None:
        """Take and write the batch; the next one is due ``batch_period`` later."""
        self.deadline = now + self.batch_period
        self._record_batch()

    def _record_batch(self) -> int:
        batch: list[tuple[int, int, str, bytes]] = []
        clock_now: int | None = None
        for order, topic, stamped, sub in self._inputs:
            for data, info in runtime.take_all(sub):
                stamp = cv.raw_stamp_ns(data) if stamped else None
                if stamp is None:
                    if self.lockstep:
                        if clock_now is None:
                            clock_now = self.get_clock().now().nanoseconds
                        stamp = clock_now
                    else:
                        stamp = int(info['received_timestamp'])
                batch.append((stamp, order, topic.name, data))
                if stamped and topic is not contract.DIAGNOSTICS:
                    self.running = True
        if not batch:
            return 0
        batch.sort(key=lambda m: (m[0], m[1]))
        write = self.writer.write
        try:
            for stamp, _, name, data in batch:
                write(name, stamp, data)
        except BagError as err:
            raise runtime.RunError(f'recorder: {err}') from err
        self.received += len(batch)
        if any(m[2] != contract.DIAGNOSTICS.name for m in batch):
            self._last_rx = time.monotonic()
        return len(batch)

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
            executor.spin_once(timeout_sec=0.02)
            self._record_batch()
        self._record_batch()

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
