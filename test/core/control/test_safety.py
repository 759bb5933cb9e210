"""Sensor-stream supervision, the command gate and soft angle limits (the rule the observer,
the controller node and the offline loop share)."""

import dataclasses
import math

import numpy as np
import pytest

from barrel_ros.core.control.safety import (
    CommandGate,
    Gate,
    GuardParams,
    SampleLimits,
    StreamGuard,
    Verdict,
    soft_limit,
)
from barrel_ros.core.loop import ClosedLoop, SampleRecord
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import Measurement
from barrel_ros.core.run_config import RunConfig

TS = 0.002
LIMITS = SampleLimits.for_rig(RigParameters())
GOOD = (0.6, 1e6, 6e6)  # rad, Pa gauge, Pa gauge


def guard(stale: int = 5) -> StreamGuard:
    return StreamGuard(stale, TS, LIMITS)


def test_limits_derive_from_the_rig_and_sensor_parameters() -> None:
    rig = RigParameters()
    assert LIMITS.min_angle == pytest.approx(-math.radians(2.0))
    assert LIMITS.max_angle == pytest.approx(rig.linkage.angle_max + math.radians(2.0))
    assert LIMITS.min_pressure == -rig.oil.atmospheric  # 0 Pa absolute
    assert LIMITS.max_pressure == pytest.approx(1.05 * rig.sensors.pressure_range)
    assert LIMITS.step_bound(1) == pytest.approx(2.0 * TS + 4 * math.pi / 16384)


def test_first_valid_sample_starts_the_stream_then_samples_are_valid() -> None:
    g = guard()
    assert g.sample(0, 0.0, *GOOD) == Verdict.RESTART
    assert g.sample(1, TS, *GOOD) == Verdict.VALID


@pytest.mark.parametrize(('angle', 'p1', 'p2', 'why'), [
    (1e30, 1e6, 6e6, 'impossible angle'),             # one encoder sample of 1e30 rad
    (math.radians(-3.0), 1e6, 6e6, 'impossible angle'),
    (math.radians(78.0), 1e6, 6e6, 'impossible angle'),
    (0.6, 1e12, 6e6, 'impossible pressure p1'),         # one port-A sample of 1e12 Pa
    (0.6, 1e6, -5e6 - 101325.0, 'impossible pressure p2'),  # −5 MPa absolute
    (0.6, 1e6, -101326.0, 'impossible pressure p2'),    # just below 0 Pa absolute
    (0.6, 1e6, 26.5e6, 'impossible pressure p2'),       # above full scale + 5 %
    (math.nan, 1e6, 6e6, 'non-finite'),
    (0.6, math.inf, 6e6, 'non-finite'),
])
def test_impossible_samples_are_invalid_and_say_why(angle: float, p1: float, p2: float,
                                                    why: str) -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert g.sample(1, TS, angle, p1, p2) == Verdict.INVALID
    assert why in g.reason
    assert g.sample(2, 2 * TS, *GOOD) == Verdict.RESTART


def test_readings_at_the_edges_of_the_possible_range_are_valid() -> None:
    g = guard()
    assert g.sample(0, 0.0, 0.0, -101325.0, 25e6) == Verdict.RESTART
    assert g.sample(1, TS, 0.0, 0.0, 26.2e6) == Verdict.VALID


def test_an_angle_step_faster_than_the_rig_can_move_is_invalid() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    bound = LIMITS.step_bound(1)
    assert g.sample(1, TS, 0.6 + 0.9 * bound, 1e6, 6e6) == Verdict.VALID
    assert g.sample(2, 2 * TS, 0.6 + 0.9 * bound + 1.1 * bound, 1e6, 6e6) == Verdict.INVALID
    assert 'impossible angle step' in g.reason
    # the step bound grows with the samples lost in between
    g2 = guard()
    g2.sample(0, 0.0, *GOOD)
    assert g2.sample(4, TS, 0.6 + 3.5 * LIMITS.max_step, 1e6, 6e6) == Verdict.VALID


def test_a_spike_is_invalid_and_the_stream_restarts_from_the_next_possible_sample() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert g.sample(1, TS, 0.9, 1e6, 6e6) == Verdict.INVALID   # 17° in 2 ms
    assert g.sample(2, 2 * TS, *GOOD) == Verdict.RESTART
    assert g.sample(3, 3 * TS, *GOOD) == Verdict.VALID
    assert (g.invalid_samples, g.breaks) == (1, 1)


def test_nan_breaks_the_stream_and_the_next_valid_sample_restarts_it() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert g.sample(1, TS, math.nan, 1e6, 6e6) == Verdict.INVALID
    assert g.sample(2, 2 * TS, 0.6, math.inf, 6e6) == Verdict.INVALID
    assert g.sample(3, 3 * TS, *GOOD) == Verdict.RESTART
    assert (g.invalid_samples, g.breaks) == (2, 1)


def test_silence_longer_than_stale_periods_is_stale_and_forces_a_restart() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert not g.is_stale(4 * TS)
    assert g.is_stale(6 * TS)
    assert g.sample(1, 7 * TS, *GOOD) == Verdict.RESTART


def test_index_jumps_ahead_or_back_are_breaks_and_the_stream_resumes() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert g.sample(3, TS, *GOOD) == Verdict.VALID               # lost two: tolerated
    assert g.sample(20, 2 * TS, *GOOD) == Verdict.RESTART        # lost 16: broke
    assert g.sample(1_000_020, 3 * TS, *GOOD) == Verdict.RESTART  # far ahead
    assert 'index jumped' in g.reason
    assert g.sample(21, 4 * TS, *GOOD) == Verdict.RESTART        # back: a break again
    assert g.sample(22, 5 * TS, *GOOD) == Verdict.VALID           # and it resumes


def test_a_non_finite_estimate_is_invalid_for_the_controller() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD, 0.6, 0.0, 0.0, 0.0)
    assert g.sample(1, TS, *GOOD, math.nan, 0.0, 0.0, 0.0) == Verdict.INVALID
    assert 'estimate' in g.reason


def test_command_gate_commands_zero_from_a_fault_until_recovery_then_resumes() -> None:
    gate = CommandGate(guard(), recovery_samples=3)
    assert gate.sample(0, 0.0, *GOOD)        # the first valid sample starts control
    assert gate.event == Gate.NONE
    assert gate.sample(1, TS, *GOOD)
    assert not gate.sample(2, 2 * TS, 1e30, 1e6, 6e6)
    assert gate.event == Gate.FAULT
    assert 'impossible angle' in gate.message
    allowed = [gate.sample(k, k * TS, *GOOD) for k in range(3, 7)]
    assert allowed == [False, False, True, True]  # restart + 1 more recovering, then control
    assert gate.faults == 1


def test_command_gate_stale_stream_is_a_fault_once_control_started() -> None:
    gate = CommandGate(guard(), recovery_samples=2)
    assert not gate.stale(1.0)                   # nothing received: not stale, no fault
    gate.sample(0, 0.0, *GOOD)
    assert gate.stale(1.0)
    assert gate.faulted
    assert 'no sensor sample' in gate.message
    assert not gate.sample(1, 1.0 + TS, *GOOD)   # restart: recovering
    assert gate.sample(2, 1.0 + 2 * TS, *GOOD)   # recovered
    assert gate.event == Gate.RECOVERED


def test_soft_limits_stop_only_commands_that_drive_further_out() -> None:
    low, high = 0.02, 1.29
    assert soft_limit(3.0, 1.30, low, high) == (0.0, True)
    assert soft_limit(-3.0, 1.30, low, high) == (-3.0, False)
    assert soft_limit(-3.0, 0.01, low, high) == (0.0, True)
    assert soft_limit(3.0, 0.01, low, high) == (3.0, False)
    assert soft_limit(3.0, 0.6, low, high) == (3.0, False)


class _CorruptRig:
    """The real emulator with one measurement replaced (fault injection into the loop)."""

    def __init__(self, rig: object, at: int, **fields: float) -> None:
        self._rig = rig
        self._at = at
        self._fields = fields

    def __getattr__(self, name: str) -> object:
        return getattr(self._rig, name)

    def step(self, u: float) -> Measurement:
        m: Measurement = self._rig.step(u)  # type: ignore[attr-defined]
        return dataclasses.replace(m, **self._fields) if m.index == self._at else m


#: One impossible sample of each kind, and where the offline runs below get it.
FAULTS = [{'angle': 1e30}, {'pressure_a': 1e12}, {'pressure_b': -5.1e6}]
AT = 600


def corrupted_run(fault: dict[str, float]) -> tuple[ClosedLoop, list[SampleRecord]]:
    """A 3 s offline sine run whose sample :data:`AT` is replaced by ``fault``."""
    loop = ClosedLoop(RunConfig(trajectory='sine', duration=3.0))
    loop.rig = _CorruptRig(loop.rig, AT, **fault)  # type: ignore[assignment]
    return loop, list(loop.records())


@pytest.mark.parametrize('fault', FAULTS)
def test_offline_loop_commands_zero_on_an_impossible_sample_and_recovers(
        fault: dict[str, float]) -> None:
    loop, records = corrupted_run(fault)
    at = AT
    u = np.array([r.control.u for r in records])
    xi1 = np.array([r.estimate.position for r in records])
    recovery = GuardParams().recovery_samples
    assert math.isnan(xi1[at]), 'the observer must not integrate an impossible sample'
    assert np.all(np.isfinite(xi1[at + 1:]))
    assert np.all(u[at:at + recovery] == 0.0), u[at:at + recovery + 2]
    assert np.all(u[at + recovery:at + recovery + 5] != 0.0), 'control must resume'
    assert np.max(np.abs(u)) < 10.0, 'one impossible sample must not saturate the valve'
    assert loop.gate.faults == 1


def test_a_short_run_of_invalid_samples_resumes_the_stream_a_long_one_restarts_it() -> None:
    g = guard()
    g.sample(0, 0.0, *GOOD)
    assert g.sample(1, TS, 0.9, 1e6, 6e6) == Verdict.INVALID
    assert g.sample(2, 2 * TS, *GOOD) == Verdict.RESTART
    assert g.resume_periods == 2  # the observer predicts over the skipped sample
    assert g.sample(3, 3 * TS, *GOOD) == Verdict.VALID
    assert g.resume_periods == 0
    for k in range(4, 11):  # invalid for longer than stale_periods (5)
        assert g.sample(k, k * TS, math.nan, 1e6, 6e6) == Verdict.INVALID
    assert g.sample(11, 11 * TS, *GOOD) == Verdict.RESTART
    assert g.resume_periods == 0  # the state is too old: re-initialise
    assert g.sample(30, 12 * TS, *GOOD) == Verdict.RESTART  # an index jump: never resumed
    assert g.resume_periods == 0


@pytest.mark.parametrize('fault', FAULTS)
def test_one_impossible_sample_is_skipped_and_the_observer_goes_on_without_a_bump(
        fault: dict[str, float]) -> None:
    # re-initialised, the observer would restart at zero velocity while the barrel moves,
    # and the law would push it on until it had to brake at full scale (seen live, issue 14)
    _loop, records = corrupted_run(fault)
    at = AT
    estimated = np.array([r.estimate.velocity for r in records])
    assert abs(estimated[at - 1]) > 0.005  # the barrel moves there [rad/s]
    # the estimate goes on from where it was (re-initialised, it would be 0 exactly)
    assert estimated[at + 1] == pytest.approx(estimated[at - 1], rel=0.5)
    assert np.max(np.abs([r.control.u for r in records])) < 10.0
