"""Safety, with the real nodes: a stalled or corrupt sensor stream, and bad valve commands.

* Stream stopped (the stand-in rig pauses its sensors for 100 periods) → the controller sends
  0 V within ``safety.stale_periods`` (+ scheduling slack) periods and only 0 V until the
  stream is back, raises ERROR on /diagnostics, and resumes control after
  ``safety.recovery_samples`` valid samples. A NaN encoder angle → 0 V for that sample and
  the recovery samples, ERROR, then control again; the observer's estimate for it is NaN and
  carries the measured NaN (which is how the controller sees it).
* The plant never integrates NaN/inf commands and clamps out-of-range ones to ±10 V
  (ground truth ``u_applied``), counts both on /diagnostics, and its watchdog holds 0 V when
  commands stop.

Periods are counted by the rig's (or plant's) own sample clock, not measured in seconds.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time
from pathlib import Path

import numpy as np

from barrel_ros.bag.reader import read_bag, read_statuses
from barrel_ros.core import contract

from .conftest import PYTHON, Processes, wait_for
from .test_fail_safe import controlled_run, node_pid
from .test_hil import hil_run

STALE = 25      # safety.stale_periods (config/suite.yaml)
RECOVERY = 5    # safety.recovery_samples
SLACK = 10      # scheduling slack on a loaded 2-core machine [periods]


def diagnostics(bag: Path) -> list[tuple[str, int, str, dict[str, str]]]:
    """Every status recorded on /diagnostics: (name, level, message, values)."""
    return [(s.name, s.level, s.message, s.values) for s in read_statuses(bag)]


def test_stalled_and_nan_sensor_streams_command_zero_raise_error_and_recover(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    pause_at, pause_len, nan_at, nan_len = 300, 100, 800, 3
    rc, out, rig = hil_run(procs, ros_env, bag, '2.4', '--pause-at', str(pause_at),
                           '--pause-len', str(pause_len), '--nan-at', str(nan_at),
                           '--nan-len', str(nan_len))
    assert rc == 0, out
    first = rig['first_command']
    assert isinstance(first, int)
    commands = [(int(t), float(u)) for t, u in rig['commands']]  # type: ignore[union-attr]

    # --- stream paused at rig tick p0 for pause_len ticks
    p0, p1 = first + pause_at, first + pause_at + pause_len
    during = [(t, u) for t, u in commands if p0 <= t < p1]
    zeros = [t for t, u in during if u == 0.0]
    assert zeros, 'no 0 V command while the sensor stream was stopped'
    assert zeros[0] - p0 <= STALE + SLACK, f'0 V only {zeros[0] - p0} periods after the stop'
    assert all(u == 0.0 for t, u in during if t >= zeros[0]), 'non-zero command while stale'
    assert any(u != 0.0 for t, u in commands if t >= p1 + RECOVERY + SLACK), 'no recovery'

    ros = read_bag(bag)
    state = ros[contract.CONTROLLER_STATE.name]
    u = dict(zip(state.index.tolist(), state.column('u').tolist(), strict=True))
    # the first samples after the pause are recovery samples: 0 V
    back = [k for k in sorted(u) if k >= p1][:RECOVERY - 1]
    assert back
    assert all(u[k] == 0.0 for k in back), [u[k] for k in back]
    assert any(u[k] != 0.0 for k in sorted(u) if k >= p1 + RECOVERY)

    # --- NaN encoder for nan_len samples from rig tick n0 (= sample index)
    n0 = first + nan_at
    bad = list(range(n0, n0 + nan_len + RECOVERY - 1))
    assert all(u.get(k, 0.0) == 0.0 for k in bad), [u.get(k) for k in bad]
    assert any(u[k] != 0.0 for k in sorted(u) if k > bad[-1] + 1)
    est = ros[contract.ESTIMATE.name]
    xi1 = dict(zip(est.index.tolist(), est.column('xi1').tolist(), strict=True))
    theta = dict(zip(est.index.tolist(), est.column('theta_measured').tolist(), strict=True))
    nan_samples = range(n0, n0 + nan_len)
    assert all(k in xi1 and math.isnan(xi1[k]) and math.isnan(theta[k]) for k in nan_samples), \
        'the observer must publish a NaN estimate with the measured NaN for an invalid sample'
    assert all(math.isfinite(v) for _, v in commands)

    status = diagnostics(bag)
    ctrl = [(lvl, msg) for name, lvl, msg, _ in status if name == 'barrel_ros/controller']
    assert any(lvl == 2 and 'no sensor sample' in msg for lvl, msg in ctrl), ctrl
    assert any(lvl == 2 and 'non-finite' in msg for lvl, msg in ctrl), ctrl
    assert any(lvl == 0 and 'recovered' in msg for lvl, msg in ctrl), ctrl
    assert any(name == 'barrel_ros/observer' and lvl == 2 for name, lvl, _, _ in status)


COMMANDER = r'''
import math, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from barrel_ros.nodes.runtime.transport import configure_transport
configure_transport()  # the suite's discovery timing: matched within the run's first second
rclpy.init()
node = rclpy.create_node('bad_commander')
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(Float64, '/barrel/valve_command', qos)
last = int(sys.argv[1])
values = [math.nan, math.inf, -math.inf, 50.0, -50.0, 1.0]
sent = []
heard = [time.monotonic(), -1]  # when a sample last came, the highest index heard
def on_sample(msg):
    k = int(msg.header.frame_id)
    heard[:] = [time.monotonic(), max(heard[1], k)]
    # one bad command per sensor sample, by the plant's own clock, until sample `last`: the
    # plant's watchdog then has the rest of the run to hold 0 V, however late this matched
    if k < last and pub.get_subscription_count() >= 2:  # the plant and the recorder listen
        pub.publish(Float64(data=values[len(sent) % len(values)]))
        sent.append(k)
node.create_subscription(JointState, '/barrel/encoder', on_sample, qos)
while heard[1] < last - 1:  # (a late tick of the plant may drop any one index)
    rclpy.spin_once(node, timeout_sec=0.05)
    if time.monotonic() - heard[0] > 10.0:
        sys.exit(f'no encoder sample for 10 s; commanded {len(sent)} samples')
if not sent:
    sys.exit(f'the plant ran to sample {heard[1]} before its readers matched: nothing sent')
print(f'commanded samples {sent[0]}..{sent[-1]}: {len(sent)} commands', flush=True)
node.destroy_node()
rclpy.shutdown()
'''


def test_plant_never_integrates_nan_clamps_out_of_range_and_watchdog_holds_zero(
        procs: Processes, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    rec = procs.node('recorder', f'bag:={bag}', 'suite_nodes:=[plant,recorder]')
    wait_for(lambda: '[recorder]: started' in procs.output('recorder'), 60, 'the recorder')
    cmd = procs.start([PYTHON, '-c', COMMANDER, '700'], 'commander')
    plant = procs.node('plant', 'start_handshake:=true', 'initial_angle_from_run_config:=false',
                       'duration:=3.0', 'watchdog_timeout:=0.05', 'suite_nodes:=[plant,recorder]')
    assert plant.wait(timeout=120) == 0, procs.output('plant')
    assert cmd.wait(timeout=60) == 0, procs.output('commander')
    assert Processes.stop(rec) == 130  # stopped by SIGINT: 128 + 2
    ros = read_bag(bag)
    applied = ros[contract.GROUND_TRUTH.name].column('u_applied')
    assert np.all(np.isfinite(applied))
    assert np.all(np.abs(applied) <= 10.0)
    assert np.any(applied == 10.0)
    assert np.any(applied == -10.0)
    assert applied[-1] == 0.0  # commands stopped: the watchdog holds 0 V
    final = [v for name, _, _, v in diagnostics(bag) if name == 'barrel_ros/plant'][-1]
    assert int(final['rejected_nonfinite']) > 0
    assert int(final['clamped']) > 0
    assert int(final['watchdog_trips']) >= 1
    status = [(lvl, msg) for name, lvl, msg, _ in diagnostics(bag) if name == 'barrel_ros/plant']
    assert any(lvl == 2 and 'holding 0 V' in msg for lvl, msg in status)


#: How long the trajectory process is frozen [s] (150 periods: far beyond its preview of 20
#: references and the controller's wait of ``safety.stale_periods``).
FREEZE = 0.3


def test_a_frozen_trajectory_gets_every_sample_zero_volts_recorded_then_control_resumes(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """HIL: the trajectory process is stopped (SIGSTOP) mid-run for 0.3 s and then continued.

    What a starved or hung reference generator does: the controller waits up to
    ``safety.stale_periods`` samples for the late references, then sends 0 V. Every sample it
    took still gets one command and its state record (those it held while waiting too: a CI
    run lost the records of 25 such samples), the valve holds the last command no longer than
    the wait, the reason is on /diagnostics, and control resumes once references come again.
    """
    bag, rig_out, proc, rig = controlled_run(procs, ros_env, tmp_path, duration='3')
    trajectory = node_pid(Path(f'{bag}.logs'), 'trajectory')  # in HIL it runs alone
    os.kill(trajectory, signal.SIGSTOP)
    try:
        time.sleep(FREEZE)
    finally:
        os.kill(trajectory, signal.SIGCONT)
    rc = proc.wait(timeout=120)
    assert Processes.stop(rig) == 0
    assert rc == 0, procs.output('launch')

    ctrl = [(lvl, msg, values) for name, lvl, msg, values in diagnostics(bag)
            if name == 'barrel_ros/controller']
    ros = read_bag(bag)
    state = ros[contract.CONTROLLER_STATE.name]
    ks, us = state.index.tolist(), state.column('u').tolist()
    u = dict(zip(ks, us, strict=True))
    # every sample of the run (from its first reference, 1500 samples) got exactly one record
    k0 = int(ros[contract.REFERENCE.name].index[0])
    run = range(k0, k0 + 1500)
    assert [k for k in run if k not in u] == [], 'samples of the run without a controller record'
    # the freeze: the longest of the controller's waits for references that ran out
    starved = sorted({int(m.group(1)) for _, msg, _ in ctrl
                      for m in [re.match(r'no reference since sample (\d+)', msg)] if m})
    assert starved, [msg for _, msg, _ in ctrl]

    def held(last_ref: int) -> list[int]:  # the samples after it, up to control again
        resumed = next((k for k in ks if k > last_ref and u[k] != 0.0), ks[-1] + 1)
        return list(range(last_ref + 1, resumed))

    last_ref = max(starved, key=lambda n: len(held(n)))
    zeroed = held(last_ref)
    assert len(zeroed) >= FREEZE / 0.002 / 2, f'only {len(zeroed)} samples without a reference'
    assert all(u[k] == 0.0 for k in zeroed)
    assert int(ctrl[-1][2]['no_reference']) >= FREEZE / 0.002 / 2
    # the rig: the command of the last referenced sample, then 0 V within the wait, and only
    # 0 V until control resumed
    data = json.loads(rig_out.read_text())
    commands = [(int(t), float(v)) for t, v in data['commands']]
    after = [(t, v) for t, v in commands if t > last_ref + 1]
    zero_at = next(t for t, v in after if v == 0.0)
    print(f'frozen trajectory: {len(zeroed)} samples without a reference; 0 V at the rig '
          f'{zero_at - last_ref - 1} periods after the last referenced sample')
    assert zero_at - (last_ref + 1) <= STALE + SLACK, (
        f'the valve held its command for {zero_at - last_ref - 1} periods')
    resumed = zeroed[-1] + 1
    assert all(v == 0.0 for t, v in after if zero_at <= t <= resumed)
    assert sum(1 for k in ks if k > resumed and u[k] != 0.0) > 300, 'control did not resume'
