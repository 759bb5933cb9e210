"""The slice strategies of bench/executor_leak.py keep spin_slice's semantics (fake executor)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))

import executor_leak as el


class FakeClock:
    """``time.monotonic`` that moves only when the fake executor spins."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class FakeExecutor:
    """Each spin runs the next scripted callback (or none) and advances the clock by ``step``."""

    def __init__(self, clock: FakeClock, callbacks: list[Callable[[], None] | None],
                 step: float) -> None:
        self.clock = clock
        self.callbacks = callbacks
        self.step = step
        self.spins: list[tuple[str, float]] = []

    def _run(self, timeout: float) -> None:
        self.clock.now += min(self.step, timeout)
        callback = self.callbacks.pop(0) if self.callbacks else None
        if callback is not None:
            callback()

    def spin_once(self, timeout_sec: float) -> None:
        self.spins.append(('spin_once', timeout_sec))
        self._run(timeout_sec)

    def spin_until_future_complete(self, future: Any, timeout_sec: float) -> None:
        self.spins.append(('until', timeout_sec))
        self._run(timeout_sec)


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    fake = FakeClock()
    monkeypatch.setattr(el.time, 'monotonic', fake)
    return fake


def test_spin_once_loop_runs_callbacks_until_the_slice_is_over(clock: FakeClock) -> None:
    ex = FakeExecutor(clock, [None, None, None], step=0.01)
    strategy = el.SpinOnceLoop(ex, el.Probe(None))
    strategy.slice(0.05)
    assert [s for s, _ in ex.spins] == ['spin_once'] * 5
    assert ex.spins[0][1] == pytest.approx(0.05)
    assert ex.spins[-1][1] == pytest.approx(0.01)


def test_spin_once_loop_returns_after_the_callback_that_woke_it(clock: FakeClock) -> None:
    ex = FakeExecutor(clock, [], step=0.001)
    strategy = el.SpinOnceLoop(ex, el.Probe(None))
    ex.callbacks = [None, strategy.wake, None]
    strategy.slice(0.05)
    assert len(ex.spins) == 2


def test_a_wake_outside_a_slice_does_not_cut_the_next_one(clock: FakeClock) -> None:
    ex = FakeExecutor(clock, [], step=0.01)
    strategy = el.SpinOnceLoop(ex, el.Probe(None))
    strategy.wake()
    strategy.slice(0.03)
    assert len(ex.spins) == 3


def test_the_deadline_bounds_the_slice_and_is_kept(clock: FakeClock) -> None:
    probe = el.Probe(0.002)
    probe.deadline = clock.now + 0.0015
    ex = FakeExecutor(clock, [], step=0.0005)
    el.SpinOnceLoop(ex, probe).slice(0.05)
    assert [t for _, t in ex.spins] == pytest.approx([0.0015, 0.001, 0.0005])
    assert clock.now == pytest.approx(100.0015)
    assert probe.deadline == pytest.approx(100.0 + 0.0035)
    assert len(probe.lateness) == 1


def test_a_due_deadline_is_kept_without_spinning(clock: FakeClock) -> None:
    probe = el.Probe(0.002)
    probe.deadline = clock.now - 0.0001
    ex = FakeExecutor(clock, [], step=0.001)
    el.SpinOnceLoop(ex, probe).slice(0.05)
    assert ex.spins == []
    assert probe.deadline == pytest.approx(clock.now - 0.0001 + 0.002)


def test_new_future_slice_is_one_call_and_a_wake_completes_its_future(clock: FakeClock) -> None:
    ex = FakeExecutor(clock, [], step=0.001)
    strategy = el.NewFuture(ex, el.Probe(None))
    seen: list[bool] = []

    def wake_and_look() -> None:
        strategy.wake()
        seen.append(strategy._wake.done())

    ex.callbacks = [wake_and_look]
    strategy.slice(0.05)
    assert [s for s, _ in ex.spins] == ['until']
    assert seen == [True]
