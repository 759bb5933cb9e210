"""Property-based tests of the stream guard and the command gate on hostile sample streams.

Whatever the stream — any index (in order, repeated, far ahead, backwards), any float (NaN,
±inf, 1e308, subnormal) — the guard never raises, the gate never lets an impossible sample be
controlled, and a stream that becomes possible again always gets control back after
``recovery_samples`` valid samples.
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from barrel_ros.core.control.safety import CommandGate, SampleLimits, StreamGuard, Verdict
from barrel_ros.core.rig.params import RigParameters

TS = 0.002
LIMITS = SampleLimits.for_rig(RigParameters())
RECOVERY = 5

anything = st.floats(allow_nan=True, allow_infinity=True)
angles = st.one_of(anything, st.floats(-0.1, 1.4))
pressures = st.one_of(anything, st.floats(-2e5, 3e7))
indices = st.one_of(st.integers(0, 10**12), st.integers(-5, 5))
samples = st.lists(st.tuples(indices, angles, pressures, pressures), max_size=60)


@settings(max_examples=300, deadline=None)
@given(samples)
def test_the_guard_never_raises_and_an_impossible_sample_is_always_invalid(
        stream: list[tuple[int, float, float, float]]) -> None:
    guard = StreamGuard(25, TS, LIMITS)
    for i, (k, angle, p1, p2) in enumerate(stream):
        verdict = guard.sample(k, i * TS, angle, p1, p2)
        assert verdict in (Verdict.VALID, Verdict.INVALID, Verdict.RESTART)
        if LIMITS.check(angle, p1, p2):
            assert verdict == Verdict.INVALID
            assert guard.reason


@settings(max_examples=300, deadline=None)
@given(samples, st.floats(0.0, 1.3), st.floats(0.0, 2.5e7), st.floats(0.0, 2.5e7))
def test_the_gate_never_controls_an_impossible_sample_and_always_recovers(
        stream: list[tuple[int, float, float, float]], angle: float, p1: float,
        p2: float) -> None:
    gate = CommandGate(StreamGuard(25, TS, LIMITS), RECOVERY)
    t = 0.0
    for k, a, q1, q2 in stream:
        t += TS
        allowed = gate.sample(k, t, a, q1, q2, 0.0, 0.0, 0.0, 0.0)
        if LIMITS.check(a, q1, q2):
            assert not allowed
    # then a possible, steady stream: control within recovery_samples (+1 for the break a
    # jump from wherever the hostile stream left the index counts as)
    start = max((k for k, *_ in stream), default=0) + 1000
    allowed = [gate.sample(start + i, t + (i + 1) * TS, angle, p1, p2, angle, 0.0, 0.0, 0.0)
               for i in range(RECOVERY + 1)]
    assert allowed[-1], (gate.message, allowed)
    assert not gate.faulted


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=40))
def test_a_non_finite_estimate_is_never_controlled(estimates: list[float]) -> None:
    gate = CommandGate(StreamGuard(25, TS, LIMITS), RECOVERY)
    for i, x in enumerate(estimates):
        value = math.nan if i % 7 == 3 else x
        allowed = gate.sample(i, i * TS, 0.6, 1e6, 6e6, value, 0.0, 0.0, 0.0)
        if math.isnan(value):
            assert not allowed
