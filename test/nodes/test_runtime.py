"""The node runtime in one process: polled subscriptions, deadlines, and the readers' QoS."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64

from barrel_ros.core import contract
from barrel_ros.nodes import runtime, wire


@pytest.fixture
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


class _Probe(runtime.SuiteNode):
    def __init__(self, ctx: Context) -> None:
        super().__init__('runtime_probe', context=ctx)
        qos = runtime.reader_qos(contract.VALVE_COMMAND, lockstep=True, depth=100)
        self.polled = self.create_polled_subscription(Float64, '/runtime_probe/x', qos)
        self.dispatched: list[bytes] = []
        self.create_subscription(Float64, '/runtime_probe/y', self.dispatched.append, qos,
                                 raw=True)
        self.pub_x = self.create_publisher(Float64, '/runtime_probe/x', qos)
        self.pub_y = self.create_publisher(Float64, '/runtime_probe/y', qos)
        self.deadlines: list[float] = []

    def on_deadline(self, now: float) -> None:
        self.deadlines.append(now)
        self.deadline = now + 0.005 if len(self.deadlines) < 5 else None


def test_polled_messages_wait_in_dds_until_taken_and_deadlines_are_kept(
        context: Context) -> None:
    node = _Probe(context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        assert node.polled not in list(node.subscriptions)  # the executor never sees it
        deadline = time.monotonic() + 10
        while node.pub_x.get_subscription_count() < 1 or node.pub_y.get_subscription_count() < 1:
            assert time.monotonic() < deadline, 'the probe did not match itself'
            runtime.spin_slice(executor, node, 0.05)
        for v in (1.0, 2.0, 3.0):
            node.pub_x.publish(wire.encode_float64(v))
            node.pub_y.publish(wire.encode_float64(v))
        node.deadline = time.monotonic() + 0.005
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            runtime.spin_slice(executor, node, 0.05)
        # the dispatched subscription got its messages through the executor ...
        assert [wire.decode_float64(d) for d in node.dispatched] == [1.0, 2.0, 3.0]
        # ... the polled one's stayed queued until taken, in order, with receive times
        taken = runtime.take_all(node.polled)
        assert [wire.decode_float64(d) for d, _ in taken] == [1.0, 2.0, 3.0]
        assert all(info['received_timestamp'] > 0 for _, info in taken)
        assert runtime.take_all(node.polled) == []
        # five deadlines, 5 ms apart, none early
        assert len(node.deadlines) == 5
        gaps = [b - a for a, b in zip(node.deadlines, node.deadlines[1:], strict=False)]
        assert all(g >= 0.005 for g in gaps), gaps
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


def test_control_path_readers_are_best_effort_in_real_time_and_reliable_in_lockstep() -> None:
    realtime = runtime.reader_qos(contract.ESTIMATE, lockstep=False)
    lockstep = runtime.reader_qos(contract.ESTIMATE, lockstep=True, depth=64)
    assert realtime.reliability == ReliabilityPolicy.BEST_EFFORT
    assert lockstep.reliability == ReliabilityPolicy.RELIABLE
    assert lockstep.depth == 64
    # the writers keep the contract's reliability (a best-effort writer would lose the recorder)
    assert runtime.publisher_qos(contract.ESTIMATE, False).reliability == \
        ReliabilityPolicy.RELIABLE
