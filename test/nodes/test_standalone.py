"""The plant alone, as the rig: it streams at once, and its clock never stretches.

* ``plant`` with no parameters at all (no config/suite.yaml, no run config) publishes encoder,
  pressures and ground truth from its ``initial_angle`` at once, holds 0 V until valve
  commands arrive, and its watchdog brings the valve back to 0 V when they stop.
* Real time keeps the emulated physics locked to the wall clock: a plant stopped for a while
  (SIGSTOP, under load) integrates the periods it missed and goes on with the sample the time
  says: the samples in between are an index gap (a DAQ's dropped frames), counted in its
  ``dropped_samples``; its run of N samples spans N periods of wall time. Asserted on sample
  indices against the stamps' elapsed periods, with slack, never on a timing tolerance.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

from barrel_ros.core import contract

from .conftest import PYTHON, Processes, wait_for

LISTENER = Path(__file__).with_name('stream_listener.py')
TS_NS = 2_000_000
HOLD_DELAY = 2      # samples the emulator's I/O delay line holds the start-up hold voltage
SLACK = 25          # periods: scheduling slack on a loaded 2-core machine


def listen(procs: Processes, out: Path, *args: str) -> Any:
    progress = out.with_suffix('.progress')
    proc = procs.start([PYTHON, str(LISTENER), '--out', str(out), '--progress', str(progress),
                        *args], 'listener')
    return proc, progress


def count(progress: Path) -> int:
    text = progress.read_text() if progress.is_file() else ''
    return int(text) if text.isdigit() else 0


def indices(rows: list[list[Any]]) -> list[int]:
    return [int(r[0]) for r in rows]


def test_a_lone_plant_streams_at_once_holding_zero_volts_until_commanded(
        procs: Processes, tmp_path: Path) -> None:
    out = tmp_path / 'stream.json'
    lis, progress = listen(procs, out, '--command', '1.5', '--command-count', '200')
    plant = procs.node('plant')  # no parameters at all
    wait_for(lambda: count(progress) >= 1000 or plant.poll() is not None, 120,
             'a lone plant to stream 1000 samples')
    assert plant.poll() is None, procs.output('plant')
    assert Processes.stop(plant) == 130  # streams until stopped
    Processes.stop(lis)
    data = json.loads(out.read_text())
    enc = indices(data[contract.ENCODER.name])
    assert enc == sorted(set(enc))
    assert len(enc) >= 1000
    streams = [contract.ENCODER, contract.PRESSURE_A, contract.PRESSURE_B,
               contract.GROUND_TRUTH]
    start = max(indices(data[t.name])[0] for t in streams)  # each reader matched by then
    common = {k for k in enc if start <= k <= enc[-20]}
    for t in streams:
        assert set(indices(data[t.name])) >= common, t.name  # every stream, every sample
    truth = {int(k): u for k, _, u in data[contract.GROUND_TRUTH.name]}
    first = min(truth)
    # no command yet (the listener commands once 50 samples of every stream came): 0 V, once
    # the emulator's delay line has passed on the hold voltage it starts with
    before = [truth[k] for k in range(first, first + 40) if k in truth and k >= HOLD_DELAY]
    assert len(before) >= 20, 'no sample before the first command'
    assert all(u == 0.0 for u in before), before
    applied = [u for u in truth.values() if u == 1.5]
    assert applied, 'the commands were never applied'
    last = [truth[k] for k in sorted(truth)[-100:]]
    assert all(u == 0.0 for u in last), 'the watchdog did not bring the valve back to 0 V'
    plant_status = [s for s in data['status'] if s[0] == 'barrel_ros/plant']
    assert int(plant_status[-1][3]['watchdog_trips']) >= 1
    log = procs.output('plant')
    assert 'waiting' not in log
    m = re.search(r'sample 0 at ([0-9.]+)°', log)
    assert m, log
    assert abs(float(m.group(1)) - 36.0) < 0.1  # initial_angle's default, 36°


def test_a_stalled_plant_catches_up_and_its_clock_never_stretches(
        procs: Processes, tmp_path: Path) -> None:
    samples = 3000  # --duration 6
    loads = [procs.start(['sh', '-c', 'exec yes > /dev/null'], f'load{i}') for i in range(2)]
    try:
        out = tmp_path / 'stream.json'
        lis, progress = listen(procs, out)
        plant = procs.node('plant', 'duration:=6.0')
        wait_for(lambda: count(progress) >= 500 or plant.poll() is not None, 120,
                 'the plant to stream')
        os.kill(plant.pid, signal.SIGSTOP)
        stopped = time.monotonic()
        time.sleep(0.3)
        os.kill(plant.pid, signal.SIGCONT)
        resumed = time.monotonic()
        assert plant.wait(timeout=120) == 0, procs.output('plant')
        wait_for(lambda: count(progress) >= 1000, 60, 'the listener')
        time.sleep(0.5)  # the last samples reach the listener
        Processes.stop(lis)
    finally:
        for load in loads:
            Processes.stop(load, signal.SIGKILL)
    data = json.loads(out.read_text())
    rows = [(int(k), int(s)) for k, s in data[contract.ENCODER.name]]
    enc = [k for k, _ in rows]
    assert enc == sorted(set(enc))
    assert enc[-1] == samples - 1, 'the run\'s last sample is always published'
    log = procs.output('plant')
    m = re.search(r'run complete: 3000 samples .*, (\d+) samples dropped', log)
    assert m, log
    dropped = int(m.group(1))
    # the stall is an index gap at least as long as the stop (the periods went on meanwhile)
    gaps = [b - a - 1 for a, b in itertools.pairwise(enc)]
    stall = int((resumed - stopped) * 1e9 / TS_NS)
    assert max(gaps) >= stall - SLACK, (max(gaps), stall)
    assert dropped >= stall - SLACK, (dropped, stall)
    # dropped samples are never published: each one dropped after a status the listener got
    # (the plant's sample index and dropped count then) is missing from the stream it saw
    status = [s for s in data['status'] if s[0] == 'barrel_ros/plant']
    seen = [s[3] for s in status if 'sample' in s[3] and int(s[3]['sample']) >= enc[0]]
    assert seen, 'no status from the plant while the listener listened'
    since, dropped_then = int(seen[0]['sample']), int(seen[0]['dropped_samples'])
    missing = sum(b - a - 1 for a, b in itertools.pairwise(k for k in enc if k >= since))
    assert missing >= dropped - dropped_then, (missing, dropped, dropped_then)
    # locked to the wall clock: sample k is stamped k periods after the first one seen
    k0, s0 = rows[0]
    lag = [(s - s0) / TS_NS - (k - k0) for k, s in rows]
    print(f'stall of {stall} periods; {dropped} samples dropped in all; lag at the end '
          f'{min(lag[-50:]):.1f} periods, least {min(lag):.1f}')
    assert min(lag[-50:]) <= SLACK, f'the stream fell {min(lag[-50:]):.0f} periods behind'
    assert min(lag) >= -SLACK, 'the stream ran ahead of the wall clock'
    assert int(status[-1][3]['dropped_samples']) == dropped
    assert all(math.isfinite(float(s[3].get('held_command_V', 0.0))) for s in status)
