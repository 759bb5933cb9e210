"""``replay``: publish a bag's recorded sensor streams back onto ROS 2.

Re-runs the observer and controller against recorded data (the real rig's, through HIL, or an
emulator run) without the rig: the node stands in for the plant and publishes the bag's
``/barrel/encoder``, ``/barrel/pressure_a`` and ``/barrel/pressure_b`` (optionally the
reference and the run configuration) exactly as recorded — the raw CDR bytes, unchanged, so
stamps and sample indices are the recorded ones.

Two modes:

* ``realtime``: every message at its recorded (bag log) time, relative to the first, scaled by
  ``rate`` (2.0 = twice as fast);
* ``lockstep``: as fast as the loop runs: all messages of sample k (same header stamp) are
  published, then the node waits for one ``/barrel/valve_command`` before publishing sample
  k+1 (a command not arriving within ``lockstep_timeout`` ends the run with status 1).

Before the first message it waits (up to ``wait_for_subscribers`` s) until every publisher has
a matched subscriber (in lockstep also the command subscription a publisher), then
``start_settle`` s more, so nothing is published into the void. ``publish_clock`` publishes
``/clock`` at each sample's stamp for nodes on sim time. It exits with status 0 after the last
message (``exit_when_done``); a bag that is missing or lacks the chosen topics is a start-up
error (status 2) naming what is missing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, String

from barrel_ros.bag.dataset import raw_messages
from barrel_ros.bag.errors import BagError
from barrel_ros.bag.reader import RawMessage
from barrel_ros.core import contract
from barrel_ros.nodes import conversions
from barrel_ros.nodes.runtime.diagnostics import OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import EXIT_FAILURE, EXIT_OK, StartupError
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    MODES,
    declare_bool,
    declare_number,
    declare_string,
    declare_string_list,
)
from barrel_ros.nodes.runtime.qos import contract_qos
from barrel_ros.nodes.runtime.suite_node import SuiteNode

USAGE = """usage: replay [--ros-args -p bag:=PATH -p mode:=realtime|lockstep ...]

Publishes a bag's recorded sensor topics (raw CDR, original stamps) with their recorded timing,
or in lockstep with /barrel/valve_command. Parameters: bag, mode, topics (default encoder and
both pressures), include_reference, include_run_config, rate, wait_for_subscribers, start_settle,
lockstep_timeout, publish_clock, exit_when_done."""

#: Message classes of the topics the node can replay.
_TYPES: dict[str, Any] = {
    'sensor_msgs/msg/JointState': JointState,
    'sensor_msgs/msg/FluidPressure': FluidPressure,
    'std_msgs/msg/String': String,
    'std_msgs/msg/Float64': Float64,
}
_SENSORS = [contract.ENCODER.name, contract.PRESSURE_A.name, contract.PRESSURE_B.name]


@dataclass(frozen=True)
class Sample:
    """The messages of one recorded sample (equal header stamps), in recorded order.

    Attributes:
        stamp_ns: Header stamp [ns] (-1 for messages without a header).
        due_ns: Recorded log time of the first message, relative to the bag's first [ns].
        messages: The messages.
    """

    stamp_ns: int
    due_ns: int
    messages: tuple[RawMessage, ...]


def group_samples(messages: list[RawMessage]) -> list[Sample]:
    """Group messages by header stamp (consecutive runs), in recorded order.

    Messages without a header (the run configuration) form their own group.
    """
    if not messages:
        return []
    t0 = messages[0].log_ns
    groups: list[Sample] = []
    current: list[RawMessage] = []
    stamp = None
    for m in messages:
        s = conversions.raw_stamp_ns(m.data) if m.msgtype in ('sensor_msgs/msg/JointState',
                                                      'sensor_msgs/msg/FluidPressure') else -1
        s = -1 if s is None else s
        if current and (s != stamp or s == -1):
            groups.append(Sample(stamp if stamp is not None else -1, current[0].log_ns - t0,
                                 tuple(current)))
            current = []
        current.append(m)
        stamp = s
    groups.append(Sample(stamp if stamp is not None else -1, current[0].log_ns - t0,
                         tuple(current)))
    return groups


class ReplayNode(SuiteNode):
    """The replay node (see the module docstring)."""

    ROLE = 'replay'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        self.bag = declare_string(self, 'bag', '',
                                          'Bag to replay: rosbag2 MCAP directory or .mcap file')
        self.mode = declare_string(
            self, 'mode', 'realtime', 'realtime (recorded timing) or lockstep (one sample per '
            'valve command)', choices=MODES)
        topics = declare_string_list(self, 'topics', _SENSORS,
                                             'Topics to replay (default: the rig sensors)')
        if declare_bool(self, 'include_reference', False,
                                'Also replay /barrel/reference'):
            topics.append(contract.REFERENCE.name)
        if declare_bool(self, 'include_run_config', False,
                                'Also replay /barrel/run_config (latched)'):
            topics.insert(0, contract.RUN_CONFIG.name)
        self.rate = float(declare_number(
            self, 'rate', 1.0, '1', (0.01, 100.0), 'Realtime mode: speed factor (2 = 2× faster)'))
        self.wait_subs = float(declare_number(
            self, 'wait_for_subscribers', 10.0, 's', (0.0, 600.0),
            'Wait this long for a matched subscriber on every topic before the first message '
            '(0 = do not wait)'))
        self.watch_peers(declare_string_list(
            self, 'wait_for_nodes', [],
            'Before the first message, wait (within wait_for_subscribers) until these suite '
            'nodes report on /diagnostics that all their links are matched (their '
            'suite_nodes must include replay\'s readers)'))
        self.start_settle = float(declare_number(
            self, 'start_settle', 0.3, 's', (0.0, 60.0),
            'Pause between all links matched and the first message (discovery completes on '
            'both sides)'))
        self.lockstep_timeout = float(declare_number(
            self, 'lockstep_timeout', 5.0, 's', (0.01, 600.0),
            'Lockstep: longest wait for the valve command of a sample'))
        self.publish_clock = declare_bool(self, 'publish_clock', False,
                                                  'Publish /clock at each sample stamp')
        self.exit_when_done = declare_bool(self, 'exit_when_done', True,
                                                   'Exit (status 0) after the last message')
        if not self.bag:
            raise StartupError('replay: parameter bag is empty; give -p bag:=PATH')
        self.samples = self._load(topics)
        self.publishers_: dict[str, Any] = {}
        for name in dict.fromkeys(m.topic for s in self.samples for m in s.messages):
            t = contract.topic(name)
            self.publishers_[name] = self.create_publisher(_TYPES[t.msgtype], name,
                                                           contract_qos(t))
        self.pub_clock = self.create_publisher(ClockMsg, contract.CLOCK.name,
                                               contract_qos(contract.CLOCK)) \
            if self.publish_clock else None
        self.lockstep = self.mode == 'lockstep'
        self.next = 0
        self.published = 0
        self.commands = 0
        self.started = False
        self._waiting_since = time.monotonic()
        self._t0 = 0.0
        self._sent_at = time.monotonic()
        self._matched_at: float | None = None
        self._clock_msg = ClockMsg()
        self.sub_cmd = self.create_subscription(
            Float64, contract.VALVE_COMMAND.name, self._on_command,
            contract_qos(contract.VALVE_COMMAND)) if self.lockstep else None
        self.diag = Diagnostics(self, 'barrel_ros/replay')
        self.diag.refresh = self._refresh
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=steady)
        self._tick: Callable[[], None] = self._lockstep_check if self.lockstep \
            else self._realtime_tick
        self._tick_timer = self.create_timer(0.001 if not self.lockstep else 0.05, self._tick,
                                             clock=steady, autostart=False)
        self.diag.set(OK, f'{len(self.samples)} samples loaded; waiting for subscribers',
                      publish_now=True)
        self.get_logger().info(f'{self.mode}: {len(self.samples)} samples of '
                               f'{sorted(self.publishers_)} from {self.bag}')

    def _load(self, topics: list[str]) -> list[Sample]:
        for name in topics:
            try:
                t = contract.topic(name)
            except KeyError as err:
                raise StartupError(f'replay: topics: {err}') from err
            if t.msgtype not in _TYPES:
                raise StartupError(f'replay: cannot replay {name} ({t.msgtype})')
        try:
            messages = list(raw_messages(self.bag, topics))
        except BagError as err:
            raise StartupError(f'replay: {err}') from err
        present = {m.topic for m in messages}
        missing = [t for t in topics if t not in present]
        if not messages or (contract.ENCODER.name in topics
                            and contract.ENCODER.name not in present):
            msg = (f'replay: {self.bag} has none of {missing or topics}: nothing to replay')
            raise StartupError(msg)
        if missing:
            self.get_logger().warning(f'the bag has no {missing}; replaying the rest')
        return group_samples(messages)

    def _refresh(self) -> None:
        self.diag.values = {'mode': self.mode, 'samples': str(len(self.samples)),
                            'next_sample': str(self.next), 'published': str(self.published),
                            'commands': str(self.commands)}

    # ------------------------------------------------------------------ start-up
    def _matched(self) -> bool:
        """Every publisher has a subscriber (and, in lockstep, a command publisher is matched)."""
        if self.sub_cmd is not None and self.sub_cmd.get_publisher_count() < 1:
            return False
        return all(p.get_subscription_count() > 0 for p in self.publishers_.values())

    def _try_start(self) -> None:
        if self.started:
            return
        now = time.monotonic()
        waited = now - self._waiting_since
        matched = self._matched() and not self.peers_pending()
        if self.wait_subs > 0.0 and not matched and waited < self.wait_subs:
            self._matched_at = None
            return
        if matched:
            if self._matched_at is None:
                self._matched_at = now
            if now - self._matched_at < self.start_settle:
                return
        if self.wait_subs > 0.0 and not matched:
            pending = self.peers_pending() or 'a subscriber on some topics'
            self.diag.set(WARN, f'still waiting for {pending} after {self.wait_subs:g} s; '
                                'replaying anyway')
        self._start_timer.cancel()
        self.stop_watching_peers()
        self.started = True
        self._t0 = time.monotonic()
        self.diag.set(OK, 'replaying', publish_now=True)
        if self.lockstep:
            self._publish_next()
            self._sent_at = time.monotonic()
        self._tick_timer.reset()

    # ------------------------------------------------------------------ publishing
    def _publish_next(self) -> None:
        """Publish the next sample.

        In lockstep, header-less messages before it (the run config) go out with it: they are
        not samples and get no command.
        """
        while self.next < len(self.samples) - 1 and self.samples[self.next].stamp_ns < 0 \
                and self.lockstep:
            self._publish_group(self.samples[self.next])
        if self.next >= len(self.samples):
            return
        self._publish_group(self.samples[self.next])
        if self.next >= len(self.samples) and self.exit_when_done and not self.lockstep:
            self.finish(EXIT_OK, f'replay complete: {self.published} messages')

    def _publish_group(self, sample: Sample) -> None:
        if self.pub_clock is not None and sample.stamp_ns >= 0:
            self._clock_msg.clock = conversions.to_time(sample.stamp_ns)
            self.pub_clock.publish(self._clock_msg)
        for m in sample.messages:
            self.publishers_[m.topic].publish(m.data)
            self.published += 1
        self.next += 1

    def _realtime_tick(self) -> None:
        elapsed = (time.monotonic() - self._t0) * self.rate * contract.NS
        while self.next < len(self.samples) and self.samples[self.next].due_ns <= elapsed:
            self._publish_next()

    def _on_command(self, _msg: Float64) -> None:
        if not self.started:
            return
        self.commands += 1
        if self.next >= len(self.samples):
            if self.exit_when_done:
                self.finish(EXIT_OK, f'replay complete: {self.published} messages, '
                                             f'{self.commands} commands')
            return
        self._publish_next()
        self._sent_at = time.monotonic()

    def _lockstep_check(self) -> None:
        if time.monotonic() - self._sent_at > self.lockstep_timeout:
            self.finish(EXIT_FAILURE,
                        f'lockstep: no {contract.VALVE_COMMAND.name} within '
                        f'{self.lockstep_timeout:g} s after sample {self.next - 1}')

    def on_shutdown(self) -> None:
        """Publish the final status and let the last messages be delivered."""
        self.diag.publish_final(self.flush_time_left())
        for pub in self.publishers_.values():
            pub.wait_for_all_acked(Duration(seconds=self.flush_time_left()))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``replay`` executable."""
    return run(ReplayNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
