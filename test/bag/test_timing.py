"""Loop timing of real-time bags: command latency without drift, out-of-range stamps reported.

The suite's recorder logs stamped messages at their stamps and the bare valve command at its
receive time, so the command latency is the bare command's receive time − its sample's stamp;
:func:`realtime_bag` writes it 0.4 ms after every sample.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from barrel_ros.bag import encode
from barrel_ros.bag.dataset import STAMP_TOLERANCE_NS, load_run, pair_commands, stamps_in_range
from barrel_ros.cli import analyze
from barrel_ros.core import contract
from test.bag.synthetic import (
    COMMAND_DELAY_NS,
    EPOCH_NS,
    TS_NS,
    Extra,
    Run,
    ptp_run,
    realtime_bag,
)

TRUE_LATENCY_MS = COMMAND_DELAY_NS / 1e6


def timing_of(bag: Path, tmp: Path) -> dict[str, object]:
    """The ``timing`` block of analyze's metrics.json."""
    assert analyze.main([str(bag), '--no-figures', '--json', str(tmp / 'm.json')]) == 0
    timing: dict[str, object] = json.loads((tmp / 'm.json').read_text())['timing']
    return timing


def zero_volt_commands(after: int, count: int) -> tuple[Extra, ...]:
    """``count`` extra 0 V bare commands (no controller state) received after sample ``after``."""
    t0 = EPOCH_NS + after * TS_NS + COMMAND_DELAY_NS
    return tuple(Extra(after, contract.VALVE_COMMAND.name, t0 + 1000 * (j + 1),
                       bytes(encode.float64(0.0))) for j in range(count))


def test_realtime_bag_reports_the_true_command_latency(tmp_path: Path) -> None:
    t = timing_of(realtime_bag(tmp_path / 'b', ptp_run()), tmp_path)
    assert t['latency_ms'] == pytest.approx(
        {'p50': TRUE_LATENCY_MS, 'p90': TRUE_LATENCY_MS, 'p99': TRUE_LATENCY_MS,
         'max': TRUE_LATENCY_MS})
    assert 'paired with the /barrel/controller/state' in str(t['latency_source'])


def test_extra_zero_volt_commands_do_not_shift_the_command_latency(tmp_path: Path) -> None:
    bag = realtime_bag(tmp_path / 'b', ptp_run(), extra=zero_volt_commands(1000, 50))
    t = timing_of(bag, tmp_path)
    # before: paired by order, every later command was 50 samples off: p50 −99.6 ms
    lat = t['latency_ms']
    assert isinstance(lat, dict)
    assert lat['p50'] == pytest.approx(TRUE_LATENCY_MS)
    assert lat['max'] == pytest.approx(TRUE_LATENCY_MS)
    assert t['unmatched_commands'] == 50
    run = load_run(bag)
    assert float(run.timing.latency.min()) == pytest.approx(TRUE_LATENCY_MS)
    assert any('50 commands match no /barrel/controller/state' in w for w in run.warnings)


def varied(run: Run) -> Run:
    """``run`` with a command that differs from sample to sample (as a controller's does)."""
    run.u = run.u + 1e-3 * np.sin(np.arange(run.n))
    return run


@pytest.mark.parametrize('make', [ptp_run, lambda: varied(ptp_run())],
                         ids=['constant command', 'varied command'])
def test_lost_bare_commands_leave_the_others_paired(tmp_path: Path, make: Callable[[], Run]
                                                    ) -> None:
    lost = tuple(range(500, 2500, 100))
    run = load_run(realtime_bag(tmp_path / 'b', make(), lost_commands=lost))
    assert run.timing.latency.size == ptp_run().n - len(lost)
    assert np.allclose(run.timing.latency, TRUE_LATENCY_MS)
    assert run.timing.unmatched_commands == 0


def test_extra_commands_equal_to_a_held_command_are_left_unmatched(tmp_path: Path) -> None:
    ref = ptp_run()  # holds 2 V for seconds: the extras repeat the held value
    extras = tuple(Extra(k, contract.VALVE_COMMAND.name,
                         EPOCH_NS + k * TS_NS + COMMAND_DELAY_NS + 300_000,
                         bytes(encode.float64(float(ref.u[k])))) for k in range(200, 260))
    run = load_run(realtime_bag(tmp_path / 'b', ref, extra=extras))
    assert run.timing.unmatched_commands == 60
    assert np.allclose(run.timing.latency, TRUE_LATENCY_MS)


def test_pairing_matches_by_value_and_order() -> None:
    commands = np.array([1.0, 0.0, 0.0, 2.0, np.nan, 3.0, 0.0])
    states = np.array([1.0, 2.0, 7.0, np.nan, 3.0, 0.0])
    received = np.arange(7, dtype=np.int64)
    unknown = np.full(6, -1, dtype=np.int64)
    # 0 V extras skipped, the 7 V command lost, NaN equals NaN, the final 0 V after 3 V
    assert pair_commands(commands, received, states, unknown).tolist() == [0, 3, -1, 4, 5, 6]


def test_pairing_in_a_hold_finds_which_state_lost_its_command() -> None:
    stamps = np.arange(6, dtype=np.int64) * TS_NS
    states = np.zeros(6)
    # every command 0.4 ms after its sample; sample 3's command was lost
    received = np.delete(stamps, 3) + COMMAND_DELAY_NS
    assert pair_commands(np.zeros(5), received, states, stamps).tolist() == [0, 1, 2, -1, 3, 4]


def test_a_far_future_stamp_is_counted_not_taken_for_an_offline_recording(
        tmp_path: Path) -> None:
    far = (2**31 - 1) * contract.NS  # the latest a header stamp can carry (year 2038)
    bag = realtime_bag(tmp_path / 'b', ptp_run(), encoder_stamps={1200: far})
    t = timing_of(bag, tmp_path)
    # before: latency switched off, "offline or lockstep recording"
    assert t['note'] is None
    lat = t['latency_ms']
    assert isinstance(lat, dict)
    assert lat['p50'] == pytest.approx(TRUE_LATENCY_MS)
    assert t['stamps_out_of_range'] == 1
    assert t['period_ms'] == pytest.approx({'p50': 2.0, 'p99': 2.0, 'max': 2.0})
    run = load_run(bag)
    assert any('1 stamps out of range' in w for w in run.warnings)
    assert run.time[1200] == pytest.approx(1200 * TS_NS / 1e9)


def test_a_negative_stamp_is_counted_and_its_time_interpolated(tmp_path: Path) -> None:
    run = load_run(realtime_bag(tmp_path / 'b', ptp_run(), encoder_stamps={0: -10**9,
                                                                           1800: -1}))
    assert run.stamps_out_of_range == 2
    assert run.time[0] == 0.0
    assert run.time[1800] == pytest.approx(1800 * TS_NS / 1e9)
    assert run.timing.latency.size == ptp_run().n - 2  # their samples are not timed
    assert np.allclose(run.timing.latency, TRUE_LATENCY_MS)


def test_a_clock_step_is_not_out_of_range(tmp_path: Path) -> None:
    n = ptp_run().n
    step = 3 * contract.NS  # the clock jumps 3 s forward at row 1500 and stays there
    stamps = {i: EPOCH_NS + i * TS_NS + step for i in range(1500, n)}
    run = load_run(realtime_bag(tmp_path / 'b', ptp_run(), encoder_stamps=stamps))
    assert run.stamps_out_of_range == 0
    assert run.timing.period_max == pytest.approx(2.0 + step / 1e6)


def test_stamps_in_range_flags_only_the_isolated_outliers() -> None:
    k = np.arange(100, dtype=np.int64)
    stamp = EPOCH_NS + k * TS_NS
    stamp[[0, 40, 99]] = [-1, stamp[40] + STAMP_TOLERANCE_NS + 1, 2**62]
    stamp[60] += STAMP_TOLERANCE_NS // 2  # late by half the tolerance: still in range
    assert np.flatnonzero(~stamps_in_range(k, stamp)).tolist() == [0, 40, 99]
