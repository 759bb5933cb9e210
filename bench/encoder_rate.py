"""Benchmark a lone plant's stream: what a rate measurement of /barrel/encoder shows (JSON).

ros2cli is not installed here, so ``ros2 topic hz`` is stood in for by a small rclpy
subscriber: it counts the ``/barrel/encoder`` messages that arrive over ``--window`` seconds
(after ``--warmup`` s of the stream) and reports

* ``rate_hz``: messages received per second (what ``ros2 topic hz`` shows: receive times);
* ``index_rate_hz``: sample indices advanced per second of the messages' own stamps (the
  emulated rig's clock: 500 Hz when it never stretches, whatever was dropped; the stamps,
  unlike the receive times, do not depend on how promptly this subscriber ran);
* ``gaps``: sample indices missing from the stream it saw (dropped or lost).

The plant is ``<prefix>/lib/barrel_ros/plant`` with no parameters at all (or ``--plant CMD``),
on domain ``--domain``, with ``--load N`` processes of ``yes >/dev/null`` (started and killed
here by PID) to load the machine.

Usage: ``python bench/encoder_rate.py [--window 10] [--load 2] [--domain 61] [--out F]``
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from suite_run import installed_prefix, suite_env  # bench/, the script's directory

_LISTENER = r'''
import json, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
warmup, window = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node('encoder_rate')
rows = []
node.create_subscription(JointState, '/barrel/encoder',
                         lambda m: rows.append((int(m.header.frame_id), time.monotonic(),
                                                m.header.stamp.sec * 10**9
                                                + m.header.stamp.nanosec)),
                         QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
ex = SingleThreadedExecutor()
ex.add_node(node)
deadline = time.monotonic() + 120.0
while not rows and time.monotonic() < deadline:
    ex.spin_once(timeout_sec=0.05)
start = time.monotonic() + warmup
end = start + window
while time.monotonic() < end:
    ex.spin_once(timeout_sec=0.01)
seen = [(k, s) for k, t, s in rows if start <= t < end]
print(json.dumps({'messages': len(seen), 'first': seen[0] if seen else (-1, 0),
                  'last': seen[-1] if seen else (-1, 0)}))
'''


def measure(window: float, warmup: float, load: int, domain: int,
            plant: list[str]) -> dict[str, Any]:
    """Start the plant and the load, count the encoder stream, stop everything started."""
    env = suite_env(domain)
    loads = [subprocess.Popen(['yes'], stdout=subprocess.DEVNULL, start_new_session=True)
             for _ in range(load)]
    proc = subprocess.Popen(plant, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        out = subprocess.run([sys.executable, '-c', _LISTENER, str(warmup), str(window)],
                             env=env, capture_output=True, text=True, timeout=window + 180,
                             check=True).stdout
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
        for p in loads:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
    data = json.loads(out)
    (k0, s0), (k1, s1) = data['first'], data['last']
    span = k1 - k0 + 1 if data['messages'] else 0
    return {'window_s': window, 'load_processes': load, 'messages': data['messages'],
            'rate_hz': data['messages'] / window,
            'index_rate_hz': (k1 - k0) / ((s1 - s0) * 1e-9) if s1 > s0 else float('nan'),
            'gaps': span - data['messages']}


def main(argv: list[str] | None = None) -> int:
    """Measure and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--window', type=float, default=10.0, help='counting window [s]')
    parser.add_argument('--warmup', type=float, default=2.0, help='stream time before [s]')
    parser.add_argument('--load', type=int, default=0, help='yes >/dev/null processes')
    parser.add_argument('--domain', type=int, default=61, help='ROS_DOMAIN_ID')
    parser.add_argument('--plant', default='', help='plant command (default: the installed '
                        'plant, no parameters)')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    args = parser.parse_args(argv)
    plant = shlex.split(args.plant) if args.plant else [
        str(installed_prefix() / 'lib' / 'barrel_ros' / 'plant')]
    t0 = time.time()
    report = {'machine': {'cpus': os.cpu_count()}, 'plant': plant, 'started': t0,
              **measure(args.window, args.warmup, args.load, args.domain, plant)}
    report['machine']['load_avg_1m_at_end'] = os.getloadavg()[0]
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
