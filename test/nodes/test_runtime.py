"""The node runtime in one process: polled subscriptions, deadlines, and the readers' QoS."""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64

from barrel_ros.core import contract
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.control.tuning import DesignBounds, observer_tuning
from barrel_ros.nodes import wire
from barrel_ros.nodes.runtime.loop import SpinLoop
from barrel_ros.nodes.runtime.params import stage_live_change
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.qos import publisher_qos, reader_qos
from barrel_ros.nodes.runtime.suite_node import SuiteNode


@pytest.fixture
def context() -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


class _Probe(SuiteNode):
    def __init__(self, ctx: Context) -> None:
        super().__init__('runtime_probe', context=ctx)
        qos = reader_qos(contract.VALVE_COMMAND, lockstep=True, depth=100)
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
            SpinLoop(executor, [node]).slice(0.05)
        for v in (1.0, 2.0, 3.0):
            node.pub_x.publish(wire.encode_float64(v))
            node.pub_y.publish(wire.encode_float64(v))
        node.deadline = time.monotonic() + 0.005
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            SpinLoop(executor, [node]).slice(0.05)
        # the dispatched subscription got its messages through the executor ...
        assert [wire.decode_float64(d) for d in node.dispatched] == [1.0, 2.0, 3.0]
        # ... the polled one's stayed queued until taken, in order, with receive times
        taken = take_all(node.polled)
        assert [wire.decode_float64(d) for d, _ in taken] == [1.0, 2.0, 3.0]
        assert all(info['received_timestamp'] > 0 for _, info in taken)
        assert take_all(node.polled) == []
        # five deadlines, 5 ms apart, none early
        assert len(node.deadlines) == 5
        gaps = [b - a for a, b in zip(node.deadlines, node.deadlines[1:], strict=False)]
        assert all(g >= 0.005 for g in gaps), gaps
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


def test_control_path_readers_are_best_effort_in_real_time_and_reliable_in_lockstep() -> None:
    realtime = reader_qos(contract.ESTIMATE, lockstep=False)
    lockstep = reader_qos(contract.ESTIMATE, lockstep=True, depth=64)
    assert realtime.reliability == ReliabilityPolicy.BEST_EFFORT
    assert lockstep.reliability == ReliabilityPolicy.RELIABLE
    assert lockstep.depth == 64
    # the writers keep the contract's reliability (a best-effort writer would lose the recorder)
    assert publisher_qos(contract.ESTIMATE, False).reliability == \
        ReliabilityPolicy.RELIABLE


class _FakeExecutor:
    """Stands in for the EventsExecutor: each ``spin_once`` runs the next scripted action and
    moves the fake clock on by ``step`` (or to the end of the timeout)."""

    def __init__(self, clock: list[float], actions: list[Callable[[], None] | None],
                 step: float) -> None:
        self.clock = clock
        self.actions = actions
        self.step = step
        self.timeouts: list[float] = []
        self.tasks: list[Callable[[], None]] = []

    def add_node(self, _node: object) -> bool:
        return True

    def remove_node(self, _node: object) -> None:
        pass

    def wake(self) -> None:
        pass

    def spin_once(self, timeout_sec: float) -> None:
        self.timeouts.append(timeout_sec)
        self.clock[0] += min(self.step, timeout_sec)
        action = self.actions.pop(0) if self.actions else None
        if action is not None:
            action()

    def create_task(self, callback: Callable[[], None]) -> None:
        self.tasks.append(callback)


@pytest.fixture
def fake_clock(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    clock = [1000.0]
    monkeypatch.setattr(time, 'monotonic', lambda: clock[0])
    return clock


def test_a_slice_spins_until_its_time_is_up_or_a_callback_wakes_the_loop(
        context: Context, fake_clock: list[float]) -> None:
    node = SuiteNode('runtime_slice_probe', context=context)
    try:
        executor = _FakeExecutor(fake_clock, [], step=0.01)
        SpinLoop(executor, [node]).slice(0.05)
        assert executor.timeouts == pytest.approx([0.05, 0.04, 0.03, 0.02, 0.01])
        executor = _FakeExecutor(fake_clock, [None, node.wake_loop, None], step=0.001)
        SpinLoop(executor, [node]).slice(0.05)
        assert len(executor.timeouts) == 2
        assert executor.tasks == []  # woken from the spinning thread: no task needed
        node.wake_loop()  # outside a slice: nothing to end, the next slice is whole
        executor = _FakeExecutor(fake_clock, [], step=0.02)
        SpinLoop(executor, [node]).slice(0.05)
        assert len(executor.timeouts) == 3
    finally:
        node.destroy_node()


def test_a_wake_from_another_thread_queues_a_task_that_ends_the_wait(
        context: Context, fake_clock: list[float]) -> None:
    node = SuiteNode('runtime_wake_probe', context=context)
    try:
        def wake_from_a_thread() -> None:
            thread = threading.Thread(target=node.wake_loop)
            thread.start()
            thread.join()

        executor = _FakeExecutor(fake_clock, [wake_from_a_thread], step=0.001)
        SpinLoop(executor, [node]).slice(0.05)
        assert len(executor.timeouts) == 1
        assert len(executor.tasks) == 1
    finally:
        node.destroy_node()


class _Capture:
    """A future-like object that keeps the done-callback the executor registers on it."""

    def __init__(self) -> None:
        self.callbacks: list[Any] = []

    def add_done_callback(self, callback: Any) -> None:
        self.callbacks.append(callback)

    def remove_done_callback(self, _callback: Any) -> bool:
        return True


def test_spin_slices_leave_no_pybind11_function_records_behind(context: Context) -> None:
    # Issue 9: every spin_until_future_complete creates a pybind11 function for its
    # done-callback, and pybind11 < 3.0.3 never frees the function's record object (24 bytes)
    # nor drops its reference to the record type: the type's reference count counts them.
    node = SuiteNode('runtime_leak_probe', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        capture = _Capture()
        executor.spin_until_future_complete(capture, timeout_sec=0.0)
        record_type = type(capture.callbacks[0].__self__)
        capture.callbacks.clear()
        before = sys.getrefcount(record_type)
        for _ in range(1000):
            SpinLoop(executor, [node]).slice(0.0)
        assert sys.getrefcount(record_type) == before
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


def test_a_live_change_after_the_runs_last_sample_is_refused_not_accepted_and_lost(
        context: Context) -> None:
    preset = load_preset('tuned')
    bounds = DesignBounds.for_preset(preset, math.radians(75.0))
    tuning = observer_tuning(preset.observer, bounds)
    node = rclpy.create_node('tuning_probe', context=context)
    try:
        change = [Parameter('observer.omega0', value=30.0)]
        live = stage_live_change(node, tuning, change, done=3999)
        assert live.successful
        assert tuning.pending
        tuning = observer_tuning(preset.observer, bounds)
        late = stage_live_change(node, tuning, change, done=3999,
                                 ended='run complete: 4000 samples (0 … 3999)')
        assert not late.successful
        assert late.reason == ('run complete: 4000 samples (0 … 3999): no sample is left to '
                               'apply the change to')
        assert not tuning.pending
    finally:
        node.destroy_node()
