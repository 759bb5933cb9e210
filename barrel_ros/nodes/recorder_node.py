"""``recorder``: the contract's recorded topics into a rosbag2 MCAP bag (metadata v9).

Subscribes to every recorded contract topic as serialized CDR and appends the bytes unchanged
with :class:`~barrel_ros.bag.writer.BagWriter` (explicit QoS per topic from the contract).

**Batches.** The recorder is not on the control path, so no message wakes it: its subscriptions
are polled (:meth:`~barrel_ros.nodes.runtime.SuiteNode.create_polled_subscription`) and every
``batch_period`` it takes what DDS has queued on each topic (reliable, 5000 deep), sorts the
batch by log time and writes it. At 500 Hz that is one wake-up per batch instead of about four
per sample.

**Log times** (:mod:`~barrel_ros.nodes.runtime.log_time`, the viewer's rule too): the bag
timestamp of a per-sample message (and of diagnostics) is its header stamp, so a lockstep bag is
identical from run to run and aligns with the offline loop's. Headerless messages (valve
command, run config) get the time DDS received them (real time: ``received_timestamp`` of the
message info, system clock = the node's ROS time), or in lockstep the node's sim time when
taken.

**Hostile input.** Every message received is written or dropped and counted, never allowed to
break the bag: a header stamp outside what a bag can hold (negative, or beyond 2⁶³ ns) is
recorded at its receive time instead (counted in ``restamped``), a message the bag writer
refuses is dropped (counted in ``dropped``).

**Lost messages.** A recorder that falls behind (stopped, or starved on a loaded machine) is
repaired by DDS from each writer's history (real time: 1 s of samples; lockstep: 10 s) and its
socket's receive buffer (4 MiB, about 2 s of the run's traffic). Stalled for longer, it misses
what the writers no longer hold. It counts those from each message's publication sequence
number (the writer's own count of what it published: a sample the plant never published, a
late tick, is no gap) on the topics one writer publishes, the per-sample streams and the valve
command, and says so at once: a WARN on ``/diagnostics`` (``lost``: the total, and per topic),
one log line at the first loss, and the count per topic in its final line. The bag lacks
exactly those. A gap seen while a second writer is on the topic (the sequences of two writers
interleave) is not counted. (DDS's own *message lost* event is not used: rmw_fastrtps 8.4.3
can deadlock taking it while a receive thread reports a loss, ros2/rmw_fastrtps#890; a
recorder stuck that way was killed and its bag never finalised.)

The pending MCAP chunk is flushed every ``flush_period`` seconds (wall clock), so a hard kill
loses at most about that much; SIGINT/SIGTERM drain what DDS still holds (until nothing the run's
own nodes write arrived for ``drain_quiet``: in HIL the rig's sensor stream goes on and does not
count), then finalise the bag (summary, chunk index, ``metadata.yaml``). The bag is finalised
in the node's shutdown, which runs in a ``finally`` (:func:`~barrel_ros.nodes.runtime.run`): an
exception anywhere still leaves a finalised bag.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, String

from barrel_ros.bag.errors import BagError
from barrel_ros.bag.writer import BagWriter
from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.nodes import conversions
from barrel_ros.nodes.runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import EXIT_FAILURE, RunError, StartupError
from barrel_ros.nodes.runtime.log_time import STAMPED, LogTimes
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    declare_mode,
    declare_run_id,
    declare_section,
    declare_string,
)
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.suite_node import SuiteNode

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
#: Subscriber history depth: the recorder must never drop a sample while it catches up.
DEPTH = 5000


@dataclasses.dataclass(frozen=True)
class RecorderSettings:
    """Numeric parameters of the recorder.

    Attributes:
        flush_period: Chunk flush period (wall clock) [s].
        batch_period: Period of taking and writing queued messages (wall clock) [s].
        drain_quiet: On stop, record until nothing the run's nodes write arrived for this long
            [s] (the rig's own stream in HIL does not count).
        drain_timeout: On stop, longest drain [s].
    """

    flush_period: float = spec(1.0, 's', (0.05, 60.0), 'designed',
                               'Close the pending MCAP chunk this often (wall clock)')
    batch_period: float = spec(0.02, 's', (0.001, 1.0), 'designed',
                               'Take and write what DDS has queued this often (wall clock)')
    drain_quiet: float = spec(0.3, 's', (0.01, 10.0), 'designed',
                              "On stop: keep recording until nothing the run's nodes write "
                              "(the rig's stream in HIL aside) arrived for this long")
    drain_timeout: float = spec(10.0, 's', (0.0, 600.0), 'designed',
                                'On stop: longest time spent draining')


class RecorderNode(SuiteNode):
    """The recorder node (see the module docstring)."""

    ROLE = 'recorder'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        bag = declare_string(self, 'bag', '', 'Bag directory to create (must not exist)')
        if not bag:
            raise StartupError('recorder: parameter "bag" is required: '
                                       '--ros-args -p bag:=bags/<name>')
        settings = RecorderSettings(**declare_section(self, RecorderSettings))
        self.flush_period = settings.flush_period
        self.batch_period = settings.batch_period
        self.drain_quiet = settings.drain_quiet
        self.drain_timeout = settings.drain_timeout
        try:
            self.writer = BagWriter(bag)
            self.writer.open()
        except BagError as err:
            raise StartupError(f'recorder: {err}') from err
        self.bag = bag
        self.received = 0
        self.dropped = 0
        #: Messages lost (published, and no longer held by their writer when asked), per topic.
        self.lost: dict[str, int] = {}
        #: The last publication sequence number taken on each single-writer topic.
        self._sequence: dict[str, int] = {}
        self._sequenced = frozenset(t.name for t in contract.RECORDED
                                    if t.per_sample or t is contract.VALVE_COMMAND)
        self.lockstep = declare_mode(self) == 'lockstep'
        self.log_times = LogTimes(self, self.lockstep)
        self.run_id = declare_run_id(self)
        self._last_rx = time.monotonic()
        self._inputs: list[tuple[int, contract.Topic, bool, Any]] = []
        subs = []
        for order, topic in enumerate(contract.RECORDED):
            qos = conversions.qos_profile(topic.qos, depth=max(topic.qos.depth, DEPTH)
                                 if topic.per_sample or topic is contract.VALVE_COMMAND
                                 or topic is contract.DIAGNOSTICS else topic.qos.depth)
            sub = self.create_polled_subscription(MSG_TYPES[topic.msgtype], topic.name, qos)
            self._inputs.append((order, topic, topic.msgtype in STAMPED, sub))
            if topic is not contract.DIAGNOSTICS:
                subs.append((topic, sub))
        self.diag = Diagnostics(self, 'barrel_ros/recorder')
        self.setup_links(self.diag, [], subs)
        #: The topics whose quiet ends the drain on stop: those the run's own nodes write. In
        #: HIL the rig's sensors stream on after the run (no plant among ``suite_nodes``); a
        #: drain that waited for them to go quiet ran its whole ``drain_timeout`` (10 s) and
        #: filled the bag with samples from after the run.
        self._run_written = frozenset(
            t.name for t in contract.RECORDED if t is not contract.DIAGNOSTICS
            and (not self.suite_nodes or t.publisher in self.suite_nodes))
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
        """Take what DDS queued on every topic and write it, sorted by log time."""
        batch = self._take_batch()
        if not batch:
            return 0
        batch.sort(key=lambda m: (m[0], m[1]))
        write = self.writer.write
        for stamp, _, name, data in batch:
            try:
                write(name, stamp, data)
            except (BagError, ValueError, OverflowError) as err:
                self.dropped += 1
                self.diag.set(WARN, f'dropped a message on {name} the bag refused ({err})')
            except OSError as err:
                raise RunError(f'recorder: cannot write {self.bag}: {err}') from err
        self.received += len(batch)
        if any(m[2] in self._run_written for m in batch):
            self._last_rx = time.monotonic()
        return len(batch)

    def _take_batch(self) -> list[tuple[int, int, str, bytes]]:
        """``(log time [ns], topic order, topic, CDR bytes)`` of every queued message."""
        batch: list[tuple[int, int, str, bytes]] = []
        log_time = self.log_times.of
        self.log_times.new_batch()
        for order, topic, stamped, sub in self._inputs:
            sequenced = topic.name in self._sequenced
            for data, info in take_all(sub):
                if sequenced:
                    self._follow_sequence(topic.name, info.get('publication_sequence_number'))
                stamp = log_time(topic, data, info)
                if topic is contract.RUN_CONFIG:
                    self._check_run_config(data)
                batch.append((stamp, order, topic.name, data))
                if stamped and topic is not contract.DIAGNOSTICS:
                    self.running = True
        return batch

    def _check_run_config(self, data: bytes) -> None:
        """A run configuration of another run on the domain: record it, then stop (runs mix)."""
        if not self.run_id:
            return
        try:
            # (not RunConfig.from_json: importing the loop costs the recorder 2 s of start-up)
            config = json.loads(deserialize_message(data, String).data)
            if not isinstance(config, dict):
                raise TypeError(f'a JSON {type(config).__name__}, not an object')
            other = str(config.get('run_id', ''))
        except (ValueError, TypeError, RecursionError) as err:
            other = f'unreadable ({err})'
        if other != self.run_id and self.exit_code is None:
            reason = (f'a run configuration of another run ({other!r}, not {self.run_id!r}) is '
                      f'on ROS_DOMAIN_ID {self.domain_id()}: two runs on one domain would mix; '
                      'the bag is finalised with what was recorded')
            self.diag.set(ERROR, reason)
            self.finish(EXIT_FAILURE, reason)

    def _follow_sequence(self, topic: str, number: object) -> None:
        """Count the messages of ``topic`` skipped before publication sequence ``number``."""
        if not isinstance(number, int):
            return  # (an RMW that gives none)
        last = self._sequence.get(topic)
        self._sequence[topic] = number
        # (a first message, a writer that started afresh or another writer's: no gap to count)
        if last is not None and number > last + 1 and self.count_publishers(topic) <= 1:
            self._on_lost(topic, number - last - 1)

    def _on_lost(self, topic: str, change: int) -> None:
        """``change`` messages of ``topic`` will never arrive: say so.

        One line at the first loss; the WARN on /diagnostics follows the count.
        """
        first = not self.lost
        self.lost[topic] = self.lost.get(topic, 0) + change
        reason = (f'lost {sum(self.lost.values())} messages ({self._lost_text()}): the '
                  'recorder fell behind by more than its writers and its receive buffer hold; '
                  'the bag lacks them')
        before = self.diag.level
        if before <= WARN:  # (an ERROR standing keeps its message: the count is in values)
            self.diag.set(WARN, reason, publish_now=first)
        if first and before >= WARN:  # (set logs a line only when the level changes)
            self.get_logger().warning(f'WARN: {reason}')

    def _lost_text(self) -> str:
        return ', '.join(f'{t} {n}' for t, n in self.lost.items())

    def _refresh(self) -> None:
        self.diag.values = {'bag': self.bag, 'messages': str(self.received),
                            'restamped': str(self.log_times.restamped),
                            'dropped': str(self.dropped),
                            'lost': str(sum(self.lost.values())),
                            **{t: str(n) for t, n in self.writer.counts.items()},
                            **{f'lost {t}': str(n) for t, n in self.lost.items()}}

    def _flush(self) -> None:
        try:
            self.writer.flush()
        except OSError as err:
            self.diag.set(ERROR, f'cannot write {self.bag}: {err}')
            self.finish(EXIT_FAILURE, f'recorder: cannot write {self.bag}: {err}')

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
        if self.lost:
            self.get_logger().warning(f'the bag lacks {sum(self.lost.values())} messages its '
                                      f'writers published: {self._lost_text()}')


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``recorder`` executable."""
    return run(RecorderNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
