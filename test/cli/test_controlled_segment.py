"""analyze on a HIL bag: the run is its controlled segment, and the summary says what was left.

In HIL the rig streams its encoder and pressures before the trajectory starts and after the
controller stops; the recorder records them. Missed samples and latency count only the
samples from the first to the last with both a reference and a command.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from barrel_ros.bag.dataset import load_run
from barrel_ros.cli import analyze
from test.bag.synthetic import COMMAND_DELAY_NS, PTP_PHASES, TS, ptp_run, realtime_bag, sine_run

BEFORE, AFTER = 4210, 4263  # as in the first HIL run of issue 9
FIRST_TICK = 3084  # the rig's tick count when the recorder started


def analysed(bag: Path, tmp: Path, capsys: pytest.CaptureFixture[str]
             ) -> tuple[dict[str, Any], str, str]:
    assert analyze.main([str(bag), '--no-figures', '--json', str(tmp / 'm.json')]) == 0
    out = capsys.readouterr()
    return json.loads((tmp / 'm.json').read_text()), out.out, out.err


def test_hil_bag_is_analysed_over_its_controlled_segment(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = sine_run(duration=12.0)
    bag = realtime_bag(tmp_path / 'hil', run, index_offset=FIRST_TICK, rig_before=BEFORE,
                       rig_after=AFTER)
    doc, out, err = analysed(bag, tmp_path, capsys)
    timing = doc['timing']
    # before: "missed 8473" and a latency p50 of 8420 ms (commands paired by order from the
    # rig's first sample)
    assert timing['missed'] == 0
    assert timing['latency_ms']['p50'] == pytest.approx(COMMAND_DELAY_NS / 1e6)
    assert timing['samples'] == run.n
    assert timing['first_index'] == FIRST_TICK + BEFORE
    assert timing['last_index'] == FIRST_TICK + BEFORE + run.n - 1
    seg = doc['segment']
    assert (seg['left_before'], seg['left_after']) == (BEFORE, AFTER)
    note = (f'left out {BEFORE} samples before the first reference and command and {AFTER} '
            'after the last reference and command: the rig streamed outside the run')
    assert seg['note'].startswith(note)
    assert note in out  # the summary on the terminal
    assert note in err  # and the warning
    assert doc['samples'] == run.n
    assert doc['exclude_before_s'] == 4.0
    assert doc['whole_run']['t_start_s'] == pytest.approx(4.0)  # the blend-in, from the start


def test_missed_samples_inside_the_segment_are_still_counted(tmp_path: Path) -> None:
    bag = realtime_bag(tmp_path / 'hil', ptp_run(), rig_before=500, rig_after=300,
                       skip=(1000, 1001), no_command=(2000,))
    t = load_run(bag).timing
    assert (t.missed_encoder, t.missing_command, t.missed) == (2, 1, 3)


def test_hil_ptp_phases_are_timed_from_the_start_of_the_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = realtime_bag(tmp_path / 'hil', ptp_run(), rig_before=BEFORE, rig_after=AFTER)
    doc, _, _ = analysed(bag, tmp_path, capsys)
    got = [(p['label'], p['t_start_s']) for p in doc['phases']]
    assert got == [(label, pytest.approx(a, abs=TS)) for label, a, *_ in PTP_PHASES]


def test_a_bag_recorded_only_while_controlled_leaves_nothing_out(tmp_path: Path) -> None:
    run = load_run(realtime_bag(tmp_path / 'b', ptp_run()))
    assert run.segment is not None
    assert run.segment.note == ''
    assert not any('left out' in w for w in run.warnings)
