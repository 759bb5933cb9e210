"""The trajectory node with a stand-in encoder: references ahead, and never an unchecked one.

A separate process publishes the encoder (as the rig would, every 2 ms, ``frame_id`` = tick)
and records every reference it receives.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

from .conftest import PYTHON, Processes

ENCODER = r'''
import json, math, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
angle, seconds, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
rclpy.init()
node = rclpy.create_node('encoder_standin')
qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(JointState, '/barrel/encoder', qos)
refs = []
def on_ref(m):
    stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
    refs.append((int(m.header.frame_id), list(m.position), stamp))
node.create_subscription(JointState, '/barrel/reference', on_ref, qos)
while pub.get_subscription_count() < 1:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
k, t0 = 0, time.monotonic()
stamps = {}
while time.monotonic() - t0 < seconds:
    msg = JointState()
    msg.header.frame_id = str(k)
    now = time.time_ns()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
    stamps[k] = now
    msg.name, msg.position = ['barrel_elevation'], [angle]
    pub.publish(msg)
    k += 1
    end = t0 + k * 0.002
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))
json.dump({'refs': refs, 'published': k, 'stamps': stamps}, open(out, 'w'))
'''


def _run(procs: Processes, tmp_path: Path, angle_deg: float,
         seconds: float) -> tuple[subprocess.Popen[str], dict[str, object]]:
    script = tmp_path / 'encoder.py'
    script.write_text(ENCODER, encoding='utf-8')
    out = tmp_path / 'refs.json'
    traj = procs.node('trajectory', 'trajectory:=ptp', 'preview:=20')
    enc = procs.start([PYTHON, str(script), str(math.radians(angle_deg)), str(seconds),
                       str(out)], 'encoder')
    assert enc.wait(timeout=seconds + 60) == 0, procs.output('encoder')
    return traj, json.loads(out.read_text())


def test_references_go_out_ahead_of_their_samples_with_planned_stamps(
        procs: Processes, tmp_path: Path) -> None:
    traj, data = _run(procs, tmp_path, 20.0, 1.5)
    assert traj.poll() is None, procs.output('trajectory')  # still running: the PTP lasts 20 s
    refs = data['refs']
    assert isinstance(refs, list)
    index = [r[0] for r in refs]
    assert index == list(range(index[0], index[0] + len(index))), 'a reference is missing'
    published = data['published']
    assert isinstance(published, int)
    # the node keeps 10 to 20 samples ahead of the latest encoder sample it has seen
    assert index[-1] >= published - 1 + 5, (index[-1], published)
    assert index[-1] <= published - 1 + 20 + 10
    # references start from the first encoder angle, stamped with their sample's planned time
    assert math.isclose(refs[0][1][0], math.radians(20.0), abs_tol=1e-12)
    stamps = data['stamps']
    assert isinstance(stamps, dict)
    k0 = index[0]
    # planned: an encoder stamp the node had seen + the samples in between × Ts, to the
    # nanosecond (compared with that stamp, not with the stand-in's own, jittery, clock)
    seen = {int(k): int(v) for k, v in stamps.items()}
    ts_ns = 2_000_000
    for k, _, stamp in refs[:200]:
        assert any(seen[j] + (k - j) * ts_ns == stamp for j in range(max(0, k - 40), k + 1)
                   if j in seen), (k, stamp)
        assert stamp >= stamps[str(k0)]


def test_an_infeasible_start_stops_before_any_unchecked_reference_goes_out(
        procs: Processes, tmp_path: Path) -> None:
    # from 74° the default PTP's blend-in to 20° exceeds max_speed 0.36 s in: the first
    # burst (21 samples, 42 ms, checked) goes out, then the rest fails its check
    traj, data = _run(procs, tmp_path, 74.0, 1.5)
    code = traj.wait(timeout=30)
    log = procs.output('trajectory')
    assert code == 1, log
    assert 'exceeds max_speed' in log, log
    refs = data['refs']
    assert isinstance(refs, list)
    assert refs, 'the checked first burst should have been published'
    first = refs[0][0]
    assert max(r[0] for r in refs) <= first + 20, 'a reference past the checked part went out'


def test_a_return_the_valve_cannot_follow_is_refused_at_start_up_with_the_fix(
        procs: Processes) -> None:
    traj = procs.node('trajectory', 'trajectory:=ptp', 'ptp.return_time:=3.0')
    code = traj.wait(timeout=60)
    log = procs.output('trajectory')
    assert code == 2, log
    assert 'the return demands 21.87°/s descending' in log, log
    assert 'lengthen return_time from 3 s to at least 3.2' in log, log


def test_the_papers_multisine_starts_with_a_valve_warning_in_its_log(
        procs: Processes) -> None:
    traj = procs.node('trajectory', 'trajectory:=multisine')
    deadline = time.monotonic() + 60.0
    while 'run config published' not in procs.output('trajectory'):
        assert traj.poll() is None, procs.output('trajectory')
        assert time.monotonic() < deadline, procs.output('trajectory')
        time.sleep(0.2)
    log = procs.output('trajectory')
    assert 'multisine: the falling stretch' in log, log
    assert 'full valve opening gives only 20.' in log, log
    traj.terminate()
    traj.wait(timeout=30)
