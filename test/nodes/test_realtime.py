"""A short real-time run at 500 Hz through the launch script: the loop ran and recorded.

No timing figures are asserted (that is bench/suite_realtime.py's job), only that every sample
the plant published was recorded (the samples its late ticks dropped are the only gaps), that
commands came back and that the run tracked.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import Processes, run_launch
from .test_safety import diagnostics


def test_realtime_run_closes_the_loop_and_records_every_topic(
        procs: Processes, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    probe = tmp_path / 'latency.json'  # the benchmarks' latency probe, on as they run it
    params = tmp_path / 'probe.yaml'
    params.write_text(f"plant:\n  ros__parameters:\n    latency_log: '{probe}'\n")
    rc, out = run_launch(procs, '--mode', 'realtime', '--duration', '1.5', '--seed', '2',
                         '--bag', str(bag), '--params-file', str(params))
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
    state = ros[contract.CONTROLLER_STATE.name]
    assert len(state) > len(enc) // 2
    assert set(state.index.tolist()) <= set(enc.index.tolist())
    assert len(ros[contract.VALVE_COMMAND.name]) >= len(state)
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
    # the probe pairs the commands with the samples they answer (bench/suite_run.py)
    log = json.loads(probe.read_text())
    assert log['samples'] == len(enc)
    assert len(log['latencies']) >= len(state) // 2
    # the run's end: the controller's 0 V and every node's last messages were acknowledged
    # (with Fast DDS's default 3 s heartbeat each such wait lasted 2-3 s, and the 0 V's 0.5 s
    # wait timed out at every run's end: config/fastdds.xml)
    logs = ''.join(f.read_text() for f in Path(f'{bag}.logs').glob('*.log') if not f.is_symlink())
    assert 'not acknowledged' not in logs
    assert 'not every subscriber acknowledged' not in logs
