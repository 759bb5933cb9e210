"""A short real-time run at 500 Hz through the launch script: the loop ran and recorded.

No timing figures are asserted (that is bench/suite_realtime.py's job), only that every sample
the plant published was recorded (the samples its late ticks dropped are the only gaps), that
each of them got its command (recorded, and back at the plant) and that the run tracked.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from barrel_ros.bag.reader import read_bag, read_statuses
from barrel_ros.core import contract
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.nodes.runtime.diagnostics import WARN

from .conftest import Processes, launch, run_launch, wait_for, wait_for_the_run
from .test_fail_safe import node_pid
from .test_hil import match_in_order
from .test_safety import diagnostics


def overflow_bound(arrivals_ns: list[int], depth: int, period_ns: int) -> int:
    """How many of these commands a reader ``depth`` deep, emptied every period, can overwrite.

    Commands that arrive less than half a period apart came in one burst; however a burst of
    n commands falls between the reader's takes, at most n − ``depth`` of it are overwritten
    (the reader keeps the newest ``depth``).

    Args:
        arrivals_ns: Arrival times of the commands, in order [ns].
        depth: The reader's history depth [messages].
        period_ns: Time between two takes [ns].
    """
    bound, burst = 0, 1
    for gap in np.diff(np.asarray(arrivals_ns, dtype=np.int64)).tolist():
        if gap < period_ns // 2:
            burst += 1
        else:
            bound += max(0, burst - depth)
            burst = 1
    return bound + max(0, burst - depth)


def test_realtime_run_closes_the_loop_and_records_every_topic(
        procs: Processes, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    probe = tmp_path / 'latency.json'  # the benchmarks' latency probe, on as they run it
    params = tmp_path / 'probe.yaml'
    params.write_text(f"plant:\n  ros__parameters:\n    latency_log: '{probe}'\n")
    # a user's launch: no --domain, a free one is probed for and locked
    rc, out = run_launch(procs, '--mode', 'realtime', '--duration', '1.5', '--seed', '2',
                         '--bag', str(bag), '--params-file', str(params), free_domain=True)
    assert rc == 0, out
    ros = read_bag(bag)
    samples = 750
    enc = ros[contract.ENCODER.name]
    # the emulated rig's clock never stretches: a late tick drops samples (an index gap, as a
    # DAQ's dropped frames, counted by the plant), it never delays the rest of the run
    plant = [v for name, _, _, v in diagnostics(bag) if name == 'barrel_ros/plant'][-1]
    dropped = int(plant['dropped_samples'])
    assert len(enc) == samples - dropped
    assert enc.index[0] == 0
    assert enc.index[-1] == samples - 1  # the run's last sample is always published
    assert np.all(np.diff(enc.index) > 0)
    assert np.all(np.diff(enc.stamp_ns) > 0)
    for t in (contract.PRESSURE_A, contract.PRESSURE_B, contract.GROUND_TRUTH):
        assert np.array_equal(ros[t.name].index, enc.index), t.name
    # Every sample the plant published got exactly one command, and the recorder has it: no
    # loss is allowed here. The only
    # samples missing are those the plant's late ticks never published (dropped_samples,
    # above). On the way (encoder → observer → estimate → controller) the real-time readers
    # are best effort (runtime/qos.py), so a sample lost there would be lost for good; none
    # was, in 34 runs of this test, 21 of them alongside a busy loop on one core (the control
    # path runs SCHED_FIFO; the recorder reads reliably, 5000 deep).
    state = ros[contract.CONTROLLER_STATE.name]
    assert state.index.tolist() == enc.index.tolist()
    u = state.column('u').tolist()
    # the valve command stream: those commands in sample order and nothing else but 0 V (a
    # stale stream, the run's end, the fail-safe stop), 0 V last
    sent = ros[contract.VALVE_COMMAND.name].column('data').tolist()
    where = match_in_order(u, sent)
    bare = sorted(set(range(len(sent))) - set(where))
    assert [sent[j] for j in bare] == [0.0] * len(bare)
    assert sent[-1] == 0.0
    # stamps of derived streams are copies of the sample's stamp
    order = {int(k): s for k, s in zip(enc.index, enc.stamp_ns, strict=True)}
    assert all(order[int(k)] == s for k, s in zip(state.index, state.stamp_ns, strict=True))
    truth = ros[contract.GROUND_TRUTH.name].column('theta')
    ref = ros[contract.REFERENCE.name]
    xd = dict(zip(ref.index.tolist(), ref.column('xd').tolist(), strict=True))
    kept = enc.index.tolist()
    err = [abs(t - xd[k]) for k, t in zip(kept, truth.tolist(), strict=True) if k in xd]
    assert np.degrees(max(err)) < 1.0
    assert len(ros[contract.RUN_CONFIG.name]) == 1
    # The commands the plant received, by its own count. It applies those sent before the
    # last sample's; that one, the 0 V after it (the run's end) and the fail-safe 0 V may
    # reach it after it ended the run (seen once alongside a busy loop), so the count shows
    # that it lost at least (commands before the last sample's) − received of those it
    # applies, at most 2 fewer than it did. Its valve-command reader is best effort and 10
    # deep (the contract's), emptied at every tick, so a burst of more than 10 commands
    # between two ticks overwrites the oldest. Bursts happen: the trajectory publishes the
    # references of samples 0 … 20 (its preview) and the next ones only after it checked the
    # rest of the trajectory (20–35 ms idle, longer on a loaded machine, measured before its
    # process was real-time scheduled), so the controller waits at sample 21, then catches up at
    # once. That happened in 7 of 21 runs alongside a busy loop on one core and in 1 of 13
    # without (bursts of 11–20 commands from sample 21 on, after waits of up to 47 ms; 0 to
    # 5 commands lost). An overwritten command is one the plant would not have applied (a
    # tick applies the newest command it took). So the only loss allowed is what the bursts
    # the recorder saw (by its receive times) can have overwritten; without a burst, none.
    log = json.loads(probe.read_text())
    assert log['samples'] == len(enc)
    received = int(log['commands'])
    assert received <= len(sent) - 1
    vc = ros[contract.VALVE_COMMAND.name]
    bound = overflow_bound(vc.log_ns.tolist(), contract.VALVE_COMMAND.qos.depth,
                           round(RigParameters().sensors.sample_period * contract.NS))
    lost = where[-1] - received
    assert lost <= bound, f'the plant lost {lost} valve commands, {bound} in bursts'
    # the run's end: the controller's 0 V and every node's last messages were acknowledged
    # (with Fast DDS's default 3 s heartbeat each such wait lasted 2-3 s, and the 0 V's 0.5 s
    # wait timed out at every run's end: config/fastdds.xml)
    logs = ''.join(f.read_text() for f in Path(f'{bag}.logs').glob('*.log') if not f.is_symlink())
    assert 'not acknowledged' not in logs
    assert 'not every subscriber acknowledged' not in logs


#: How long the recorder is frozen first [s]: 250 samples, half of what the real-time writers
#: hold (``runtime/qos.py``, 500) and 25 times the contract's 10.
RECORDER_FREEZE = 0.5
#: How long it is frozen the second time [s]: more than the writers' 1 s and its socket's
#: 4 MiB (about 2 s of the run's traffic) hold together.
RECORDER_STALL = 3.5


def test_a_recorder_frozen_mid_run_records_every_sample_or_reports_exactly_what_it_lost(
        procs: Processes, tmp_path: Path) -> None:
    """The recorder's process stopped (SIGSTOP) mid-run, then continued: what a recorder
    starved on a loaded machine is. Stopped for 0.5 s it is repaired from the writers' history
    and its receive buffer, and loses nothing (with the contract's 10 samples of history it
    lost up to 319 of 10 000 encoder samples beside two busy loops; with the system's 208 KiB
    receive buffer, 3 to 140 when stopped for 0.85 s). Stopped for 3.5 s it loses what neither
    holds any longer, and says so: a WARN on /diagnostics with the count per topic, equal to
    what the bag lacks, and lines in its log (the first loss, and the count at the end)."""
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    samples = 3000
    run = launch(procs, '--mode', 'realtime', '--duration', str(samples // 500), '--bag',
                 str(bag), '--no-summary')
    wait_for_the_run(run, logs)
    start = time.monotonic()  # (the plant's sample 0 is at most a poll earlier)
    recorder = node_pid(logs, 'recorder')
    for delay, freeze in ((0.8, RECORDER_FREEZE), (0.3, RECORDER_STALL)):
        time.sleep(delay)
        stalled = time.monotonic()
        os.kill(recorder, signal.SIGSTOP)
        try:
            time.sleep(freeze)
        finally:
            os.kill(recorder, signal.SIGCONT)
    assert run.wait(timeout=120) == 0, procs.output('launch')
    ros = read_bag(bag)
    statuses = read_statuses(bag)
    # the plant's final status reached the bag, though the recorder was still catching up
    # when the plant went away (it waits for its acknowledgement)
    final_plant = [s for s in statuses if s.name == 'barrel_ros/plant'][-1]
    assert final_plant.message.startswith('run complete'), final_plant
    dropped = int(final_plant.values['dropped_samples'])  # (late ticks: never published)
    # every sample before the second stop was recorded: the first stop lost nothing
    before = int((stalled - start) * 500)
    lost = [s for s in statuses if s.name == 'barrel_ros/recorder' and 'lost' in s.values]
    assert lost, 'the recorder never reported its losses on /diagnostics'
    last = lost[-1]
    for topic in (contract.ENCODER, contract.PRESSURE_A, contract.PRESSURE_B,
                  contract.GROUND_TRUTH):
        got = set(ros[topic.name].index.tolist())
        early = [k for k in range(before) if k not in got]
        assert len(early) <= dropped, (topic.name, early[:10], dropped)
        lacks = samples - dropped - len(got)
        assert lacks > 0, f'{topic.name}: nothing lost in a {RECORDER_STALL} s stall'
        # what the bag lacks is exactly what the recorder reported lost (the last report
        # recorded may come before the last losses: never more than it)
        assert int(last.values.get(f'lost {topic.name}', '0')) <= lacks, (topic.name, last)
    assert last.level == WARN, last
    assert last.message.startswith('lost '), last
    log = (logs / 'recorder.log').read_text()
    final = [line for line in log.splitlines() if 'messages its writers published' in line]
    assert len(final) == 1, log
    for topic in (contract.ENCODER, contract.PRESSURE_A, contract.PRESSURE_B,
                  contract.GROUND_TRUTH):
        lacks = samples - dropped - len(ros[topic.name])
        assert f'{topic.name} {lacks}' in final[0], (topic.name, lacks, final[0])


def test_a_recorder_hung_at_the_end_fails_the_run_and_says_its_bag_is_not_finalised(
        procs: Processes, tmp_path: Path) -> None:
    """A recorder that never stops (stopped with SIGSTOP in its drain at the run's end and left
    so: what a deadlocked one is) is ended after ``--stop-timeout`` and the launch exits 1
    naming it and the unfinalised bag; before, it exited 0 and printed the bag as if it were
    one. (Stopped in its drain, after the other nodes have flushed to it: stopped earlier,
    each of them would first wait out its 3 s flush bound.)"""
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    run = launch(procs, '--mode', 'realtime', '--duration', '1', '--bag', str(bag),
                 '--stop-timeout', '1')

    def draining() -> bool:
        log = logs / 'recorder.log'
        return run.poll() is not None or (log.is_file() and 'stopping on' in log.read_text())

    wait_for(draining, 90, "the recorder to be stopped at the run's end")
    os.kill(node_pid(logs, 'recorder'), signal.SIGSTOP)  # (the launch ends it: SIGKILL)
    assert run.wait(timeout=120) == 1, procs.output('launch')
    out = procs.output('launch')
    assert 'recorder did not stop on SIGINT and had to be ended' in out, out
    assert f'the bag {bag} was not finalised' in out, out
    assert not Path(f'{bag}.analysis').exists()  # no summary of a bag that is not one


@pytest.mark.parametrize('value', ['0', '601', '1.5', 'x'])
def test_a_stop_timeout_out_of_range_is_refused_before_anything_starts(
        procs: Processes, tmp_path: Path, value: str) -> None:
    bag = tmp_path / 'bag'
    proc = launch(procs, '--stop-timeout', value, '--bag', str(bag))
    assert proc.wait(timeout=30) == 2
    out = procs.output('launch')
    assert ('--stop-timeout must be a whole number of seconds in [1, 600], '
            f"got '{value}'") in out, out
    assert not Path(f'{bag}.logs').exists()
