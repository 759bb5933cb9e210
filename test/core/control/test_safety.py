"""Sensor-stream supervision and soft angle limits (the rule the observer and controller share)."""

import math

from barrel_ros.core.control.safety import StreamGuard, Verdict, soft_limit

TS = 0.002


def test_first_valid_sample_starts_the_stream_then_samples_are_valid() -> None:
    guard = StreamGuard(5, TS)
    assert guard.sample(0, 0.0, 0.6, 1e6, 6e6) == Verdict.RESTART
    assert guard.sample(1, TS, 0.6, 1e6, 6e6) == Verdict.VALID


def test_nan_breaks_the_stream_and_the_next_valid_sample_restarts_it() -> None:
    guard = StreamGuard(5, TS)
    guard.sample(0, 0.0, 0.6, 1e6, 6e6)
    assert guard.sample(1, TS, math.nan, 1e6, 6e6) == Verdict.INVALID
    assert guard.sample(2, 2 * TS, 0.6, math.inf, 6e6) == Verdict.INVALID
    assert guard.sample(3, 3 * TS, 0.6, 1e6, 6e6) == Verdict.RESTART
    assert (guard.invalid_samples, guard.breaks) == (2, 1)


def test_silence_longer_than_stale_periods_is_stale_and_forces_a_restart() -> None:
    guard = StreamGuard(5, TS)
    guard.sample(0, 0.0, 0.6)
    assert not guard.is_stale(4 * TS)
    assert guard.is_stale(6 * TS)
    assert guard.sample(1, 7 * TS, 0.6) == Verdict.RESTART


def test_an_index_jump_beyond_stale_periods_is_a_break() -> None:
    guard = StreamGuard(5, TS)
    guard.sample(0, 0.0, 0.6)
    assert guard.sample(3, TS, 0.6) == Verdict.VALID       # lost two samples: tolerated
    assert guard.sample(20, 2 * TS, 0.6) == Verdict.RESTART  # lost 16: the stream broke


def test_soft_limits_stop_only_commands_that_drive_further_out() -> None:
    low, high = 0.02, 1.29
    assert soft_limit(3.0, 1.30, low, high) == (0.0, True)
    assert soft_limit(-3.0, 1.30, low, high) == (-3.0, False)
    assert soft_limit(-3.0, 0.01, low, high) == (0.0, True)
    assert soft_limit(3.0, 0.01, low, high) == (3.0, False)
    assert soft_limit(3.0, 0.6, low, high) == (3.0, False)
