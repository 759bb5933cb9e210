"""The soak benchmark's arithmetic: slopes, the measured window, minutes, the probe's share."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))

import soak
from suite_run import LatencyLog


def _log(rows: list[tuple[int, int, int]], ticks: list[int], samples: int) -> LatencyLog:
    return LatencyLog(lat=np.array(rows, dtype=np.int64).reshape(-1, 3),
                      tick_ns=np.array(ticks, dtype=np.int64), samples=samples,
                      ticks=len(ticks), missed_ticks=0, late_ticks=0, commands=len(rows))


def test_slope_of_a_line_is_its_gradient() -> None:
    t = np.arange(10.0)
    assert soak.slope(t, 3.0 * t + 7.0) == pytest.approx(3.0)
    assert soak.slope(t[:2], t[:2]) is None


def test_node_memory_uses_only_the_window_after_the_warmup_and_before_the_end() -> None:
    series = soak.Series()
    for i in range(20):
        # 4 KiB per second inside [5, 15] s; a jump during the warm-up and at shutdown
        t = float(i)
        kib = 1000 + 4 * i if 5 <= i <= 15 else (50 if i < 5 else 9999)
        series.t.append(t)
        series.rss.setdefault('plant', []).append(kib)
        series.cpu.setdefault('plant', []).append(i * 100)
    out = soak.node_memory(series, warmup=5.0, end=15.0)['plant']
    assert out['samples'] == 11
    assert out['rss_kib_start'] == 1020
    assert out['rss_kib_end'] == 1060
    assert out['slope_kb_per_s'] == pytest.approx(4 * 1024 / 1e3)
    assert out['slope_mb_per_h'] == pytest.approx(4 * 1024 * 3600 / 1e6)
    assert out['slope_halves_kb_per_s'] == pytest.approx([4 * 1024 / 1e3] * 2)
    assert out['meets_target'] is False


def test_node_memory_skips_samples_of_a_process_that_is_gone() -> None:
    series = soak.Series(t=[0.0, 1.0, 2.0, 3.0], rss={'observer': [10, None, 10, 10]},
                         cpu={'observer': [0, None, 0, 0]})
    out = soak.node_memory(series, warmup=0.0, end=3.0)['observer']
    assert out['samples'] == 3
    assert out['slope_kb_per_s'] == pytest.approx(0.0)
    assert out['meets_target'] is True


def test_per_minute_counters_are_differences_placed_by_sample() -> None:
    per_min = round(60 / soak.TS)
    statuses = [
        soak.PlantStatus(1.0, {'sample': 100, 'missed_ticks': 1, 'late_ticks': 0,
                               'commands': 99}),
        soak.PlantStatus(59.0, {'sample': per_min - 10, 'missed_ticks': 3, 'late_ticks': 2,
                                'commands': per_min - 20}),
        soak.PlantStatus(119.0, {'sample': 2 * per_min - 1, 'missed_ticks': 4, 'late_ticks': 2,
                                 'commands': 2 * per_min - 30}),
    ]
    rows = soak.per_minute(statuses, None, duration=120.0)
    assert [r['missed_ticks'] for r in rows] == [3, 1]
    assert [r['late_ticks'] for r in rows] == [2, 0]
    assert [r['commands_received'] for r in rows] == [per_min - 20, per_min - 10]


def test_per_minute_latency_and_commands_that_missed_the_next_tick() -> None:
    per_min = round(60 / soak.TS)
    ms = 1_000_000
    # minute 0: every sample but two answered within 1 ms; one answered in 3 ms (late)
    rows = [(k, k * 2 * ms, k * 2 * ms + ms) for k in range(per_min) if k not in (5, 6)]
    rows.append((6, 12 * ms, 15 * ms))
    # minute 1: half the samples, all answered in 0.5 ms; the run ends there
    rows += [(k, k * 2 * ms, k * 2 * ms + ms // 2) for k in range(per_min, per_min + 100)]
    log = _log(sorted(rows), [], samples=per_min + 100)
    out = soak.per_minute([], log, duration=120.0)
    assert out[0]['commands_missed_next_tick'] == 2  # 5 never, 6 late
    assert out[0]['latency_ms']['max'] == pytest.approx(3.0)
    assert out[0]['latency_ms']['p50'] == pytest.approx(1.0)
    assert out[1]['commands_missed_next_tick'] == 0
    assert out[1]['samples'] == 100


def test_probe_growth_counts_the_entries_in_the_window() -> None:
    rows = [(k, 1_000_000_000 * k, 1_000_000_000 * k + 1) for k in range(10)]
    ticks = [500 * k for k in range(10)]
    got = soak.probe_growth(_log(rows, ticks, 10), (2_000_000_000, 6_000_000_000), (0, 1000))
    assert got['latency_entries'] == 5
    assert got['ticks'] == 3
    assert got['bytes_per_latency_entry'] % 8 == 0
    want = (5 * got['bytes_per_latency_entry'] + 3 * got['bytes_per_tick']) / 4.0
    assert got['bytes_per_s'] == pytest.approx(want)


@pytest.mark.parametrize(('nodes', 'expected'), [
    ({'plant': {'meets_target': False,
                'probe': {'probe_corrected_meets_target': True}},
      'observer': {'meets_target': True}}, True),
    ({'plant': {'meets_target': True}, 'recorder': {'meets_target': False}}, False),
    ({}, False),
])
def test_meets_target_counts_the_plant_without_its_probe(nodes: dict[str, Any],
                                                          expected: bool) -> None:
    assert soak.meets_target(nodes) is expected
